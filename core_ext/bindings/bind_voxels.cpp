// nanobind layer over noisepaint/dilate.h (a voxel field's dilated bounds) and noisepaint/within.h
// (the points within a distance of voxel centres), the GIL released.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>

#include <cstdint>
#include <utility>

#include "noisepaint/dilate.h"
#include "noisepaint/within.h"

namespace nb = nanobind;
using namespace nb::literals;

void bind_voxels(nb::module_& m) {
    using Grid = nb::ndarray<const float, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
    using Out = nb::ndarray<nb::numpy, float, nb::ndim<3>>;
    m.def(
        "dilate_min_max",
        [](Grid values, int64_t r) {
            if (r < 0) throw nb::value_error("the dilation's half-width must be >= 0");
            const int64_t n[3] = {int64_t(values.shape(0)), int64_t(values.shape(1)), int64_t(values.shape(2))};
            const size_t count = size_t(n[0] * n[1] * n[2]);
            float* lo = new float[count ? count : 1];
            float* hi = new float[count ? count : 1];
            nb::capsule own_lo(lo, [](void* p) noexcept { delete[] static_cast<float*>(p); });
            nb::capsule own_hi(hi, [](void* p) noexcept { delete[] static_cast<float*>(p); });
            {
                nb::gil_scoped_release release;
                if (count) noisepaint::dilate::min_max(values.data(), n, r, lo, hi);
            }
            const size_t shape[3] = {size_t(n[0]), size_t(n[1]), size_t(n[2])};
            return std::make_pair(Out(lo, 3, shape, own_lo), Out(hi, 3, shape, own_hi));
        },
        "values"_a, "r"_a,
        "(low, high): the minimum and maximum of values (n0, n1, n2) float32 over (2r + 1)^3 windows clamped at "
        "the border (scipy.ndimage's minimum_filter and maximum_filter with mode 'nearest').");
    using Points = nb::ndarray<const double, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu>;
    using Hops = nb::ndarray<const double, nb::shape<-1>, nb::c_contig, nb::device::cpu>;
    using Flags = nb::ndarray<nb::numpy, bool, nb::ndim<1>>;
    m.def(
        "lattice_within",
        [](Points centres, double spacing, Points points, Hops hops, int64_t max_lattice) -> std::optional<Flags> {
            if (!(spacing > 0.0)) throw nb::value_error("the lattice's spacing must be > 0");
            const size_t n = points.shape(0);
            if (hops.shape(0) != n) throw nb::value_error("hops must have one value per point");
            bool* out = new bool[n ? n : 1];
            nb::capsule own(out, [](void* p) noexcept { delete[] static_cast<bool*>(p); });
            bool done;
            {
                nb::gil_scoped_release release;
                done = noisepaint::within::lattice_within(centres.data(), int64_t(centres.shape(0)), spacing,
                                                          points.data(), int64_t(n), hops.data(), out, max_lattice);
            }
            if (!done) return std::nullopt;
            return Flags(out, {n}, own);
        },
        "centres"_a, "spacing"_a, "points"_a, "hops"_a, "max_lattice"_a,
        "Whether each point lies within its hop of some centre (noisepaint/within.h), the centres on a lattice "
        "of `spacing` up to rounding; None when the lattice would exceed max_lattice points.");
}
