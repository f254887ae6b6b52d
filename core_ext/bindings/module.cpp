// noisepaint._core: the compiled kernels. Each family binds itself; this file lists them.
#include <nanobind/nanobind.h>

namespace nb = nanobind;

void bind_gabor(nb::module_& m);
void bind_raster(nb::module_& m);

NB_MODULE(_core, m) {
    m.doc() = "noisepaint's C++ kernels. Use the noisepaint package; this module is internal.";
    bind_gabor(m);
    bind_raster(m);
}
