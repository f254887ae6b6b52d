// noisepaint._core: the compiled kernels. Each family binds itself; this file lists them.
#include <nanobind/nanobind.h>
#include <nanobind/stl/string.h>

namespace nb = nanobind;

void bind_gabor(nb::module_& m);
void bind_raster(nb::module_& m);
void bind_mesh(nb::module_& m);
void bind_lattice(nb::module_& m);
void bind_voxels(nb::module_& m);

NB_MODULE(_core, m) {
    m.doc() = "noisepaint's C++ kernels. Use the noisepaint package; this module is internal.";
    bind_gabor(m);
    bind_raster(m);
    bind_mesh(m);
    bind_lattice(m);
    bind_voxels(m);
    // how floating point was compiled: results agree bit for bit between builds that agree here
    m.def("build_info", [] {
        nb::dict d;
#if defined(__FMA__)
        d["fma"] = true;
#else
        d["fma"] = false;
#endif
#if defined(__AVX512F__)
        d["avx512f"] = true;
#else
        d["avx512f"] = false;
#endif
#if defined(NOISEPAINT_NATIVE_BUILD)
        d["native"] = true;
#else
        d["native"] = false;
#endif
        return d;
    }, "Compile-time facts about the kernels' arithmetic: fma, avx512f, native (-march=native).");
}
