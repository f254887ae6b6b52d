// nanobind layer over noisepaint/dilate.h: a voxel field's dilated bounds, the GIL released.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/pair.h>

#include <cstdint>
#include <utility>

#include "noisepaint/dilate.h"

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
}
