// nanobind layer over noisepaint/raster.h: one tile of an atlas per call, rows split into bands
// across threads (each band writes only its own rows), GIL released, Ctrl-C between bands.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>

#include <optional>
#include <thread>
#include <vector>

#include "noisepaint/colormap.h"
#include "noisepaint/parallel.h"
#include "noisepaint/raster.h"

namespace nb = nanobind;
using namespace nb::literals;

namespace {

// A NumPy array owning new memory, filled with `fill` (or left for the caller to fill).
template <class T, size_t N>
nb::ndarray<nb::numpy, T> owned(const size_t (&shape)[N], T fill, bool init = true) {
    size_t count = 1;
    for (size_t s : shape) count *= s;
    T* data = new T[count > 0 ? count : 1];
    if (init) std::fill(data, data + count, fill);
    nb::capsule owner(data, [](void* p) noexcept { delete[] static_cast<T*>(p); });
    return nb::ndarray<nb::numpy, T>(data, N, shape, owner);
}

// colour-map lookups of n values (float or double), in parallel, Ctrl-C between chunks
template <class T>
nb::ndarray<nb::numpy, float> colormap_lookup(nb::ndarray<const T, nb::ndim<1>, nb::c_contig, nb::device::cpu> values,
                                             std::optional<nb::ndarray<const T, nb::ndim<1>, nb::c_contig, nb::device::cpu>> variance,
                                             nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu> table,
                                             double span, std::optional<int> threads) {
    namespace C = noisepaint::colormap;
    const size_t n = values.shape(0);
    if (variance && variance->shape(0) != n) throw nb::value_error("variance must have one entry per value");
    if (table.shape(2) != 3 || table.shape(0) < 2 || table.shape(1) < 2)
        throw nb::value_error("table must be (sigma levels >= 2, values >= 2, 3)");
    auto out = owned<float>({n, size_t(3)}, 0.0f, false);
    const C::Table t{table.data(), table.shape(0), table.shape(1), span};
    const T* v = values.data();
    const T* s = variance ? variance->data() : nullptr;
    float* o = out.data();
    int workers = threads && *threads > 0 ? *threads : static_cast<int>(std::thread::hardware_concurrency());
    bool finished;
    {
        nb::gil_scoped_release release;
        finished = noisepaint::parallel_for(
            n, std::max(1, workers), 1 << 16,
            [&](size_t begin, size_t end, int) {
                for (size_t i = begin; i < end; ++i) C::lookup(t, double(v[i]), s ? double(s[i]) : 1.0, o + 3 * i);
            },
            [] {
                nb::gil_scoped_acquire acquire;
                return PyErr_CheckSignals() != 0;
            });
    }
    if (!finished) throw nb::python_error();
    return out;
}

}  // namespace

void bind_raster(nb::module_& m) {
    const char* colormap_doc =
        "sRGB colours (n, 3) float32 of values (n,) through a variance-blurred colour-map table (sigma levels, values, 3; "
        "linear light, values on [-span, span]); variance: the surviving fraction per value, or None. The readable "
        "version is noisepaint.colormaps.apply_reference.";
    m.def("colormap", &colormap_lookup<float>, "values"_a, "variance"_a.none(), "table"_a, "span"_a,
          "threads"_a.none() = nb::none(), colormap_doc);
    m.def("colormap", &colormap_lookup<double>, "values"_a, "variance"_a.none(), "table"_a, "span"_a,
          "threads"_a.none() = nb::none(), colormap_doc);

    m.def(
        "rasterize",
        [](nb::ndarray<const double, nb::shape<-1, 3, 2>, nb::c_contig, nb::device::cpu> tris, int64_t x0, int64_t y0,
           int64_t w, int64_t h, std::optional<int> threads) {
            namespace R = noisepaint::raster;
            if (w < 0 || h < 0) throw nb::value_error("tile width and height must be >= 0");
            const R::Tile tile{x0, y0, w, h};
            auto face = owned<int32_t>({size_t(h), size_t(w)}, -1);
            auto bary = owned<double>({size_t(h), size_t(w), size_t(3)}, 0.0);
            auto cover = owned<uint8_t>({size_t(h), size_t(w)}, 0);
            const R::Target out{face.data(), bary.data(), cover.data()};
            const size_t m = tris.shape(0);
            const double* T = tris.data();
            int workers = threads && *threads > 0 ? *threads : static_cast<int>(std::thread::hardware_concurrency());
            workers = std::max(1, workers);
            constexpr int64_t kBand = 32;
            const int64_t bands = (h + kBand - 1) / kBand;
            bool finished = true;
            int64_t overlaps = 0;
            {
                nb::gil_scoped_release release;
                std::vector<R::Prepared> prep(m);
                std::vector<std::vector<int32_t>> by_band(static_cast<size_t>(bands));
                for (size_t f = 0; f < m; ++f) {
                    prep[f] = R::prepare(T + 6 * f);
                    const R::Prepared& t = prep[f];
                    if (!t.ok) continue;
                    if (t.hi[0] < double(x0) - 2.0 || t.lo[0] > double(x0 + w) + 2.0) continue;
                    const int64_t ra = std::max<int64_t>(0, static_cast<int64_t>(std::ceil(t.lo[1] - 1.5)) - y0);
                    const int64_t rb = std::min<int64_t>(h - 1, static_cast<int64_t>(std::floor(t.hi[1] + 0.5)) - y0);
                    if (ra > rb) continue;
                    for (int64_t b = ra / kBand; b <= rb / kBand; ++b)
                        by_band[static_cast<size_t>(b)].push_back(static_cast<int32_t>(f));
                }
                std::vector<std::vector<double>> best(static_cast<size_t>(workers));
                std::vector<int64_t> band_overlaps(static_cast<size_t>(bands), 0);
                finished = noisepaint::parallel_for(
                    static_cast<size_t>(bands), workers, 1,
                    [&](size_t begin, size_t end, int worker) {
                        auto& buf = best[static_cast<size_t>(worker)];
                        buf.resize(static_cast<size_t>(kBand * std::max<int64_t>(w, 1)));
                        for (size_t b = begin; b < end; ++b) {
                            const int64_t r0 = static_cast<int64_t>(b) * kBand;
                            band_overlaps[b] = R::raster_rows(by_band[b], prep, tile, r0, std::min(h, r0 + kBand), out, buf);
                        }
                    },
                    [] {
                        nb::gil_scoped_acquire acquire;
                        return PyErr_CheckSignals() != 0;
                    });
                for (int64_t c : band_overlaps) overlaps += c;
            }
            if (!finished) throw nb::python_error();
            return nb::make_tuple(face, bary, cover, overlaps);
        },
        "triangles"_a, "x0"_a, "y0"_a, "width"_a, "height"_a, "threads"_a.none() = nb::none(),
        "Rasterisation (dilated by a texel, for bilinear lookups) of uv triangles (texel coordinates, y down) into one tile: "
        "(face (h, w) int32, -1 empty; barycentrics (h, w, 3); cover (h, w) uint8: 2 centre inside, "
        "1 centre within a texel of the triangle, 0 empty; overlaps: texels strictly inside two triangles).");

    m.def(
        "texel_samples",
        [](nb::ndarray<const int32_t, nb::ndim<2>, nb::c_contig, nb::device::cpu> face_img,
           nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu> bary_img,
           nb::ndarray<const uint8_t, nb::ndim<2>, nb::c_contig, nb::device::cpu> cover_img,
           nb::ndarray<const double, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu> V,
           nb::ndarray<const int64_t, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu> F,
           nb::ndarray<const double, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu> N,
           nb::ndarray<const double, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu> FN,
           nb::ndarray<const double, nb::shape<-1, 2>, nb::c_contig, nb::device::cpu> UV,
           nb::ndarray<const int64_t, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu> UVF,
           nb::ndarray<const double, nb::shape<-1, 3, 2>, nb::c_contig, nb::device::cpu> D, double sx, double sy,
           std::optional<nb::ndarray<const double, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu>> vdirs,
           std::optional<int> threads) {
            const size_t h = face_img.shape(0), w = face_img.shape(1);
            if (bary_img.shape(0) != h || bary_img.shape(1) != w || bary_img.shape(2) != 3 ||
                cover_img.shape(0) != h || cover_img.shape(1) != w)
                throw nb::value_error("face, barycentrics and cover images must match");
            const size_t m = F.shape(0), nv = V.shape(0);
            if (N.shape(0) != nv || FN.shape(0) != m || UVF.shape(0) != m || D.shape(0) != m ||
                (vdirs && vdirs->shape(0) != nv))
                throw nb::value_error("per-vertex and per-face arrays must match the mesh");
            const int32_t* fi = face_img.data();
            const size_t texels = h * w;
            size_t k = 0;
            for (size_t i = 0; i < texels; ++i) k += fi[i] >= 0;
            // every element is written below
            auto index = owned<int64_t>({k}, 0, false);
            auto face = owned<int64_t>({k}, 0, false);
            auto bary = owned<double>({k, size_t(3)}, 0.0, false);
            auto cover = owned<uint8_t>({k}, 0, false);
            auto pos = owned<double>({k, size_t(3)}, 0.0, false);
            auto nrm = owned<double>({k, size_t(3)}, 0.0, false);
            auto uvs = owned<double>({k, size_t(2)}, 0.0, false);
            auto fp = owned<double>({k, size_t(3), size_t(2)}, 0.0, false);
            auto dirs = owned<double>({vdirs ? k : size_t(0), size_t(3)}, 0.0, false);
            const double* vd = vdirs ? vdirs->data() : nullptr;
            double* dd_out = dirs.data();
            int64_t* ix = index.data();
            for (size_t i = 0, j = 0; i < texels; ++i)
                if (fi[i] >= 0) ix[j++] = static_cast<int64_t>(i);
            int workers = threads && *threads > 0 ? *threads : static_cast<int>(std::thread::hardware_concurrency());
            const double *bi = bary_img.data(), *v = V.data(), *n = N.data(), *fn = FN.data(), *uv = UV.data(),
                         *dd = D.data();
            const int64_t *f = F.data(), *uf = UVF.data();
            const uint8_t* ci = cover_img.data();
            double *b = bary.data(), *p = pos.data(), *q = nrm.data(), *u = uvs.data(), *g = fp.data();
            int64_t* fo = face.data();
            uint8_t* co = cover.data();
            {
            nb::gil_scoped_release release;
            noisepaint::parallel_for(
                k, std::max(1, workers), 4096,
                [&](size_t begin, size_t end, int) {
                    for (size_t j = begin; j < end; ++j) {
                        const size_t t = static_cast<size_t>(ix[j]);
                        const size_t fc = static_cast<size_t>(fi[t]);
                        fo[j] = static_cast<int64_t>(fc);
                        co[j] = ci[t];
                        const double* l = bi + 3 * t;
                        double nn[3] = {0, 0, 0}, pp[3] = {0, 0, 0}, tt[2] = {0, 0};
                        for (int c = 0; c < 3; ++c) {
                            b[3 * j + c] = l[c];
                            const size_t vi = static_cast<size_t>(f[3 * fc + c]);
                            const size_t ui = static_cast<size_t>(uf[3 * fc + c]);
                            for (int d = 0; d < 3; ++d) {
                                pp[d] += l[c] * v[3 * vi + d];
                                nn[d] += l[c] * n[3 * vi + d];
                            }
                            for (int d = 0; d < 2; ++d) tt[d] += l[c] * uv[2 * ui + d];
                        }
                        for (int d = 0; d < 3; ++d) p[3 * j + d] = pp[d];
                        for (int d = 0; d < 2; ++d) u[2 * j + d] = tt[d];
                        const double len = std::sqrt(nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]);
                        for (int d = 0; d < 3; ++d)
                            q[3 * j + d] = len > 1e-12 ? nn[d] / len : fn[3 * fc + d];
                        if (vd) {  // the direction field, interpolated and made tangent (length kept)
                            double dv[3] = {0, 0, 0};
                            for (int c = 0; c < 3; ++c) {
                                const size_t vi = static_cast<size_t>(f[3 * fc + c]);
                                for (int d = 0; d < 3; ++d) dv[d] += l[c] * vd[3 * vi + d];
                            }
                            const double* qn = q + 3 * j;
                            const double dn = dv[0] * qn[0] + dv[1] * qn[1] + dv[2] * qn[2];
                            for (int d = 0; d < 3; ++d) dd_out[3 * j + d] = dv[d] - dn * qn[d];
                        }
                        for (int r = 0; r < 3; ++r) {
                            g[6 * j + 2 * r] = dd[6 * fc + 2 * r] * sx;
                            g[6 * j + 2 * r + 1] = dd[6 * fc + 2 * r + 1] * sy;
                        }
                    }
                },
                [] { return false; });
            }
            nb::object dir_obj = nb::none();
            if (vd) dir_obj = nb::cast(dirs);
            return nb::make_tuple(index, face, bary, cover, pos, nrm, uvs, fp, dir_obj);
        },
        "face"_a, "barycentrics"_a, "cover"_a, "vertices"_a, "faces"_a, "vertex_normals"_a, "face_normals"_a,
        "uvs"_a, "uv_faces"_a, "uv_to_surface"_a, "sx"_a, "sy"_a, "vertex_directions"_a.none() = nb::none(),
        "threads"_a.none() = nb::none(),
        "The covered texels of a rasterised tile, compacted: (index, face, barycentrics, cover, positions, "
        "shading normals, uvs, footprints dP/d(texel) = dP/d(u, v) diag(sx, sy), and with vertex_directions "
        "their interpolation made tangent to the shading normal (not normalised), else None).");

    m.def(
        "pull_push",
        [](nb::ndarray<float, nb::ndim<2>, nb::c_contig, nb::device::cpu> img,
           nb::ndarray<const uint8_t, nb::ndim<2>, nb::c_contig, nb::device::cpu> filled) {
            if (img.shape(0) != filled.shape(0) || img.shape(1) != filled.shape(1))
                throw nb::value_error("image and mask must have the same shape");
            float* data = img.data();
            const uint8_t* mask = filled.data();
            const int64_t h = static_cast<int64_t>(img.shape(0)), w = static_cast<int64_t>(img.shape(1));
            nb::gil_scoped_release release;
            noisepaint::raster::pull_push(data, mask, w, h);
        },
        "image"_a, "filled"_a, "Fill the texels where filled == 0 by pull-push, in place (float32 image).");
}
