cmake_minimum_required(VERSION 3.18...3.30)
project(noisepaint_core LANGUAGES CXX)

option(NOISEPAINT_NATIVE "Optimise for the building machine's CPU (-march=native)" ON)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.9 COMPONENTS Interpreter Development.Module REQUIRED)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
find_package(nanobind CONFIG REQUIRED)
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-march=native NOISEPAINT_HAS_MARCH_NATIVE)

# The kernels' compile options, the same for every module that includes them.
function(noisepaint_kernel_options target)
  target_include_directories(${target} PRIVATE core_ext/include)
  target_compile_features(${target} PRIVATE cxx_std_17)
  # No -ffast-math: NaN inputs must stay NaN. These two let libm-free loops vectorise.
  target_compile_options(${target} PRIVATE -O3 -fopenmp-simd -fno-math-errno -fno-trapping-math)
  if(NOISEPAINT_NATIVE AND NOISEPAINT_HAS_MARCH_NATIVE)
    target_compile_options(${target} PRIVATE -march=native -mprefer-vector-width=512)
    target_compile_definitions(${target} PRIVATE NOISEPAINT_NATIVE_BUILD=1)
  endif()
endfunction()

# noisepaint._core: what the application runs
nanobind_add_module(_core NB_STATIC NOMINSIZE
  core_ext/bindings/module.cpp
  core_ext/bindings/bind_gabor.cpp
  core_ext/bindings/bind_raster.cpp
  core_ext/bindings/bind_mesh.cpp
  core_ext/bindings/bind_lattice.cpp
  core_ext/bindings/bind_voxels.cpp)
noisepaint_kernel_options(_core)

# noisepaint._verify: what the tests and benchmarks check _core against (gabor/reference.h, the
# Lagae et al. 2009 baseline, the scaling probe); the application never imports it
nanobind_add_module(_verify NB_STATIC NOMINSIZE core_ext/bindings/verify.cpp)
noisepaint_kernel_options(_verify)

nanobind_add_stub(_core_stub
  MODULE _core
  OUTPUT _core.pyi
  PYTHON_PATH $<TARGET_FILE_DIR:_core>
  DEPENDS _core)

install(TARGETS _core _verify LIBRARY DESTINATION noisepaint)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/_core.pyi DESTINATION noisepaint)

# the bundled demo meshes travel with the package (noisepaint/meshes)
install(DIRECTORY meshes/ DESTINATION noisepaint/meshes
  FILES_MATCHING PATTERN "*.obj" PATTERN "README.md")
