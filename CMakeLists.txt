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

nanobind_add_module(_core NB_STATIC NOMINSIZE
  core_ext/bindings/module.cpp
  core_ext/bindings/bind_gabor.cpp
  core_ext/bindings/bind_raster.cpp)
target_include_directories(_core PRIVATE core_ext/include)
target_compile_features(_core PRIVATE cxx_std_17)
# No -ffast-math: NaN inputs must stay NaN. These two let libm-free loops vectorise.
target_compile_options(_core PRIVATE -O3 -fopenmp-simd -fno-math-errno -fno-trapping-math)
if(NOISEPAINT_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native NOISEPAINT_HAS_MARCH_NATIVE)
  if(NOISEPAINT_HAS_MARCH_NATIVE)
    target_compile_options(_core PRIVATE -march=native -mprefer-vector-width=512)
  endif()
endif()

nanobind_add_stub(_core_stub
  MODULE _core
  OUTPUT _core.pyi
  PYTHON_PATH $<TARGET_FILE_DIR:_core>
  DEPENDS _core)

install(TARGETS _core LIBRARY DESTINATION noisepaint)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/_core.pyi DESTINATION noisepaint)

# the bundled demo meshes travel with the package (noisepaint/meshes)
install(DIRECTORY meshes/ DESTINATION noisepaint/meshes
  FILES_MATCHING PATTERN "*.obj" PATTERN "README.md")
