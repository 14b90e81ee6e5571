cmake_minimum_required(VERSION 3.25)
project(pendulum_tuner VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the tuner is a numerical tool, and an unoptimised build is ~20x slower.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(TUNER_WERROR "Treat warnings as errors" OFF)
option(TUNER_BUILD_TESTS "Build the GoogleTest suite" ON)
option(TUNER_BUILD_BENCHMARKS "Build the Google Benchmark binaries" ON)
set(TUNER_SANITIZE "" CACHE STRING "Sanitizers to enable, e.g. address,undefined or thread")
option(WITH_MPI "Spread tuner batches and compare runs over MPI ranks (OpenMPI; README)" OFF)
option(TUNER_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only; see scripts/fuzz.sh)" OFF)

# docs/model.md §9.1: no FMA contraction, so results do not depend on -march or the machine.
# -fno-tree-slp-vectorize: GCC 12.2 miscompiles vector initialiser lists at -O3 with AVX-512
# ({0.1, 0.1, 0.1, 0.0} became four 0.1s; the astsmc default-bounds check in
# tests/test_controller.cpp would catch it); it costs nothing measurable on the scalar rollout.
add_compile_options(-Wall -Wextra -Wpedantic -ffp-contract=off -fno-tree-slp-vectorize)
if(TUNER_WERROR)
  add_compile_options(-Werror)
endif()
if(TUNER_SANITIZE)
  add_compile_options(-fsanitize=${TUNER_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${TUNER_SANITIZE})
  # Debug information for the reports' stack traces, unless the flags choose a level already
  # (scripts/sanitize.sh: -g1, line tables only, which compiles about a third faster than -g).
  string(TOUPPER "${CMAKE_BUILD_TYPE}" tuner_build_type)
  if(NOT " ${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${tuner_build_type}}" MATCHES " -g")
    add_compile_options(-g)
  endif()
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(NLopt REQUIRED)
# pagmo2 (Debian's libpagmo-dev, which scripts/setup.sh installs): the pagmo:NAME optimisers.
find_package(Pagmo REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
if(WITH_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
endif()

# The pagmo plug-in (plugin/, optimizers/pagmo_plugin.hpp): its place in the build tree and in
# the install (the same place relative to bin/ in both), and the build id the loader checks
# (made once per build folder: a plug-in of another build is refused).
include(GNUInstallDirs)
set(TUNER_INSTALL_PLUGINDIR ${CMAKE_INSTALL_LIBDIR}/pendulum-tuner)
set(TUNER_PLUGIN_BUILD_DIR ${CMAKE_BINARY_DIR}/${TUNER_INSTALL_PLUGINDIR})
set(TUNER_PLUGIN_INSTALL_DIR ${CMAKE_INSTALL_FULL_LIBDIR}/pendulum-tuner)
file(RELATIVE_PATH TUNER_PLUGIN_REL_DIR /${CMAKE_INSTALL_BINDIR} /${TUNER_INSTALL_PLUGINDIR})
if(NOT TUNER_PLUGIN_BUILD_ID)
  string(RANDOM LENGTH 12 ALPHABET 0123456789abcdef tuner_random)
  set(TUNER_PLUGIN_BUILD_ID "${PROJECT_VERSION}-${tuner_random}" CACHE INTERNAL
      "the build id the pagmo plug-in and its loader share")
endif()

add_subdirectory(core)
add_subdirectory(optimizers)
add_subdirectory(plugin)
add_subdirectory(apps)
# The Python module (python/, README "Python"), when pybind11 is there; not in the sanitizer and
# fuzz builds.
set(TUNER_PYTHON_MODULE OFF)
if(NOT TUNER_SANITIZE AND NOT TUNER_FUZZ)
  add_subdirectory(python)
endif()
if(TUNER_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

if(TUNER_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(benchmarks)
endif()

if(TUNER_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()

# cmake --install: programs, data, suites, dashboard, docs, and the libraries' CMake package.
include(cmake/Install.cmake)
