add_library(tuner_core
  controller.cpp
  metrics.cpp
  scenario.cpp
  simulator.cpp
  rollout_setup.cpp
  batch_rollout.cpp
  batch_kernel.cpp
  cost_engine.cpp
  atomic_file.cpp
  json_reader.cpp
)
target_include_directories(tuner_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:include/pendulum_tuner>)
# Whoever includes these headers must not fuse multiply-adds either (docs/model.md §9.1): the
# rule travels with the target, also to users of the installed package (cmake/Install.cmake).
target_compile_options(tuner_core INTERFACE -ffp-contract=off)

# The version, from project(VERSION) alone: core/version.hpp is generated into the build folder.
configure_file(version.hpp.in ${PROJECT_BINARY_DIR}/generated/core/version.hpp @ONLY)
target_link_libraries(tuner_core
  PUBLIC TBB::tbb fmt::fmt nlohmann_json::nlohmann_json  # json_reader.hpp includes nlohmann
  PRIVATE Eigen3::Eigen)

# The batched rollout kernel once more for AVX2, chosen at run time (core/batch_rollout.cpp), so
# the build itself needs no AVX2. -mavx2 without -mfma: no fused multiply-adds can appear
# (docs/model.md §9.1; -ffp-contract=off applies as everywhere). Its own namespace keeps its
# inline code apart from the baseline copy (core/lanes.hpp).
include(CheckCXXCompilerFlag)
# AVX-512 kernel width: 16 lanes, two zmm registers per value, keep two independent chains in
# flight (measured on this Xeon: 8 lanes 94 M particle-steps/s for stsmc, 16 lanes 128 M/s).
set(TUNER_AVX512_WIDTH 16 CACHE STRING "lanes per AVX-512 kernel call (8 or 16)")
check_cxx_compiler_flag(-mavx2 TUNER_COMPILER_HAS_MAVX2)
if(TUNER_COMPILER_HAS_MAVX2 AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  add_library(tuner_core_avx2 OBJECT batch_kernel.cpp)
  target_include_directories(tuner_core_avx2 PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(tuner_core_avx2 PRIVATE -mavx2)
  target_compile_definitions(tuner_core_avx2 PRIVATE PENDULUM_SIMD_TARGET=avx2)
  target_sources(tuner_core PRIVATE $<TARGET_OBJECTS:tuner_core_avx2>)
  target_compile_definitions(tuner_core PRIVATE PENDULUM_HAVE_AVX2_KERNEL=1)
endif()

# And for AVX-512 (F + DQ), where one register holds a whole 8-lane pack. -mavx512f lets the
# compiler use FMA instructions, but -ffp-contract=off keeps it from fusing a*b+c, and the code
# calls no fma(); the bit-identity tests (tests/test_batch_rollout.cpp) run every target the CPU has.
# TUNER_AVX512_KERNEL=OFF leaves it out (scripts/sanitize.sh's clang ASan build: clang 14's
# AVX-512 object does not give the scalar path's bits on all controllers, GCC's does; see there).
option(TUNER_AVX512_KERNEL "build the AVX-512 rollout kernel where the compiler can" ON)
check_cxx_compiler_flag("-mavx512f -mavx512dq" TUNER_COMPILER_HAS_MAVX512)
if(TUNER_AVX512_KERNEL AND TUNER_COMPILER_HAS_MAVX512 AND TUNER_COMPILER_HAS_MAVX2 AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  add_library(tuner_core_avx512 OBJECT batch_kernel.cpp)
  target_include_directories(tuner_core_avx512 PRIVATE ${PROJECT_SOURCE_DIR})
  # -Wno-maybe-uninitialized: GCC 12's own _mm512_sqrt_pd (reached through stdx::sqrt) trips it
  # (GCC bug 105593, an undefined pass-through operand; fixed in GCC 13). Only this object.
  target_compile_options(tuner_core_avx512 PRIVATE -mavx512f -mavx512dq
    $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
  target_compile_definitions(tuner_core_avx512 PRIVATE PENDULUM_SIMD_TARGET=avx512
    PENDULUM_BATCH_WIDTH=${TUNER_AVX512_WIDTH})
  target_sources(tuner_core PRIVATE $<TARGET_OBJECTS:tuner_core_avx512>)
  target_compile_definitions(tuner_core PRIVATE PENDULUM_HAVE_AVX512_KERNEL=1)
endif()

# Sanitizer builds: the sanitizers named in TUNER_KERNEL_NO_SANITIZE (scripts/sanitize.sh and
# fuzz.sh set "address,undefined") are switched off for the batched SIMD kernel,
# core/batch_kernel.cpp, in all three of its compilations (generic, AVX2, AVX-512), while
# everything else keeps them. Under AddressSanitizer every vector load and store of the kernel is
# a library call (__asan_loadN/__asan_storeN), which made the ASan pass of the test suite its
# longest part by far, and with UBSan clang needs minutes of CPU per object instead of seconds. The same template, instantiated for one lane (core/simulator.cpp, what `rollout` and
# `simulate` run), stays under ASan, and the tests check the two bit for bit.
set(TUNER_KERNEL_NO_SANITIZE "" CACHE STRING
    "Sanitizers left out of the SIMD kernel objects in a sanitizer build, e.g. address")
if(TUNER_SANITIZE AND TUNER_KERNEL_NO_SANITIZE)
  set_source_files_properties(batch_kernel.cpp PROPERTIES
    COMPILE_OPTIONS "-fno-sanitize=${TUNER_KERNEL_NO_SANITIZE}")
endif()
