// Voxel fields from arrays, as gabor/varying.h reads them: shared by _core and _verify.
//   voxel_field(value, low, high, origin, h, reach, lo, hi)   a frequency field, arrays checked
//   isotropy_field(value, low, high, origin, h, reach)        an isotropy field (values in [0, 1])
//   ratio_field(grids or None)                                a frequency-ratio field (values > 0)
//   direction_voxels(value, origin, h, lines)                 a direction field (n0, n1, n2, 3)
#pragma once
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/tuple.h>

#include <cmath>
#include <optional>
#include <tuple>

#include "noisepaint/gabor/varying.h"
#include "run.h"

namespace noisepaint::bindings {

using Voxels = nanobind::ndarray<const float, nanobind::ndim<3>, nanobind::c_contig, nanobind::device::cpu>;
using DirectionArray = nanobind::ndarray<const float, nanobind::ndim<4>, nanobind::c_contig, nanobind::device::cpu>;

// one shape for the three grids; h > 0, reach >= 0, 0 < lo <= hi < inf
inline gabor::VoxelField voxel_field(const Voxels& value, const Voxels& low, const Voxels& high, const In<3>& origin,
                                     double h, double reach, double lo, double hi) {
    for (int a = 0; a < 3; ++a)
        if (low.shape(a) != value.shape(a) || high.shape(a) != value.shape(a) || value.shape(a) < 1)
            throw nanobind::value_error("the field's value, low and high grids must have one shape");
    if (!(h > 0.0) || !std::isfinite(h) || !(reach >= 0.0) || !(lo > 0.0) || !(hi >= lo) || !std::isfinite(hi))
        throw nanobind::value_error("the field needs h > 0, reach >= 0 and 0 < lo <= hi < inf");
    gabor::VoxelField field;
    field.value = value.data();
    field.low = low.data();
    field.high = high.data();
    for (int a = 0; a < 3; ++a) {
        field.n[a] = static_cast<int64_t>(value.shape(a));
        field.origin[a] = origin.data()[a];
    }
    field.h = h;
    field.reach = reach;
    field.lo = lo;
    field.hi = hi;
    return field;
}

// An optional per-impulse field (isotropy, ratio): without a value array, none (the model's
// isotropy, or ratio 1, everywhere).
struct OptionalField {
    gabor::VoxelField field;
    bool given = false;
    const gabor::VoxelField* get() const { return given ? &field : nullptr; }
};

inline OptionalField isotropy_field(const std::optional<Voxels>& value, const std::optional<Voxels>& low,
                                    const std::optional<Voxels>& high, const In<3>& origin, double h, double reach) {
    OptionalField out;
    if (!value) return out;
    if (!low || !high) throw nanobind::value_error("an isotropy field needs its value, low and high grids");
    out.field = voxel_field(*value, *low, *high, origin, h, reach, 1.0, 1.0);
    out.field.lo = 0.0;  // values clamp to [0, 1] where read
    out.field.hi = 1.0;
    out.given = true;
    return out;
}

// (value, low, high, origin, h, reach, lo, hi), as VoxelGrid holds them
using RatioGrids = std::tuple<Voxels, Voxels, Voxels, In<3>, double, double, double, double>;

inline OptionalField ratio_field(const std::optional<RatioGrids>& grids) {
    OptionalField out;
    if (!grids) return out;
    const auto& [value, low, high, origin, h, reach, lo, hi] = *grids;
    out.field = voxel_field(value, low, high, origin, h, reach, lo, hi);
    out.given = true;
    return out;
}

inline gabor::DirectionVoxels direction_voxels(const DirectionArray& value, const In<3>& origin, double h, bool lines) {
    if (value.shape(3) != 3 || !(h > 0.0) || !std::isfinite(h))
        throw nanobind::value_error("the direction voxels must be (n0, n1, n2, 3) with h > 0");
    gabor::DirectionVoxels out;
    out.value = value.data();
    for (int a = 0; a < 3; ++a) {
        out.n[a] = static_cast<int64_t>(value.shape(a));
        out.origin[a] = origin.data()[a];
    }
    out.h = h;
    out.lines = lines;
    return out;
}

}  // namespace noisepaint::bindings
