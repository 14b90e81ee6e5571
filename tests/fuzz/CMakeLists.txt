# libFuzzer targets (clang only), built when the project is configured with -DTUNER_FUZZ=ON:
#
#   cmake -S . -B build-fuzz -DTUNER_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++ \
#         -DTUNER_SANITIZE=address,undefined -DTUNER_BUILD_TESTS=OFF -DTUNER_BUILD_BENCHMARKS=OFF
#
# (scripts/fuzz.sh does this and runs them). fuzz_scenario: scenario parsing and validation, plus
# a short rollout of what parses; fuzz_cli: the command-line parsers of simulate, tuner, compare.
# Seed corpora: tests/fuzz/corpus/{scenario,cli}.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "TUNER_FUZZ needs clang and libFuzzer (Debian: clang, libclang-rt-14-dev): "
                      "configure with -DCMAKE_CXX_COMPILER=clang++ (see scripts/fuzz.sh)")
endif()

# ASan and UBSan everywhere. With TUNER_SANITIZE set (scripts/fuzz.sh sets address,undefined) the
# root CMakeLists already compiles and links every target with it; without it, add them to the
# project libraries here, and to whatever links them.
set(TUNER_FUZZ_SANITIZERS address,undefined)
set(tuner_fuzz_libraries tuner_core tuner_optimizers tuner_app_common tuner_tuning tuner_plot
    tuner_suite tuner_reproduce tuner_cli_simulate tuner_cli_tuner tuner_cli_compare)
foreach(lib IN LISTS tuner_fuzz_libraries)
  # Coverage feedback from the code under test, not only from the fuzz targets themselves.
  target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link)
  if(NOT TUNER_SANITIZE)
    target_compile_options(${lib} PRIVATE -fsanitize=${TUNER_FUZZ_SANITIZERS} -fno-omit-frame-pointer -g)
    target_link_options(${lib} INTERFACE -fsanitize=${TUNER_FUZZ_SANITIZERS})
  endif()
endforeach()

function(tuner_fuzz_target name)
  add_executable(${name} ${name}.cpp)
  # UB is a finding, not a warning to read past: no recovery.
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,${TUNER_FUZZ_SANITIZERS} -fno-sanitize-recover=all
                         -fno-omit-frame-pointer -g)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,${TUNER_FUZZ_SANITIZERS})
  target_compile_definitions(${name} PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARGN})
endfunction()

tuner_fuzz_target(fuzz_scenario tuner_core)
tuner_fuzz_target(fuzz_cli tuner_cli_simulate tuner_cli_tuner tuner_cli_compare)
