include(GoogleTest)

# One binary for the unit tests (faster to build on 2 cores), one for end-to-end tests of the
# command-line programs. Every tests/test_*.cpp file is a unit test, tests/e2e_*.cpp end to end.
file(GLOB UNIT_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
file(GLOB E2E_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/e2e_*.cpp)

# TUNER_TEST_SOURCES: build only the test files named here (file names, e.g.
# "test_cost_engine.cpp;e2e_cli.cpp"; empty: all of them). The TSan pass (scripts/sanitize.sh
# tsan) builds only the files that hold the threaded tests it runs: the other test files would
# be compiled under TSan for no test.
set(TUNER_TEST_SOURCES "" CACHE STRING "Only these test files (names; empty: every test file)")
if(TUNER_TEST_SOURCES)
  foreach(tuner_list UNIT_TEST_SOURCES E2E_TEST_SOURCES)
    set(tuner_kept)
    foreach(tuner_file IN LISTS ${tuner_list})
      get_filename_component(tuner_name ${tuner_file} NAME)
      if(tuner_name IN_LIST TUNER_TEST_SOURCES)
        list(APPEND tuner_kept ${tuner_file})
      endif()
    endforeach()
    set(${tuner_list} ${tuner_kept})
  endforeach()
  if(NOT UNIT_TEST_SOURCES)
    message(FATAL_ERROR "TUNER_TEST_SOURCES names no tests/test_*.cpp file: ${TUNER_TEST_SOURCES}")
  endif()
endif()

# The test code itself is compiled with less optimisation than the code it tests (which keeps the
# build type's flags): the tests spend their time in the project's libraries and programs, while
# optimising the tests' own code (GoogleTest's macros, JSON handling) was about half of every
# build's compile time. Measured on tests/e2e_cli.cpp (CPU seconds): GCC 12 28.7 at -O3, 16.1 at
# -O1, 10.0 at -O0; clang 14 with ASan + UBSan 31.3 at -O2, 27.3 at -O1, 12.8 at -O0. Floating
# point gives the same bits at any level here (SSE2 arithmetic, -ffp-contract=off, no fast-math),
# so no test's expectation depends on it (all tests pass at -O0 in the normal build and under the
# sanitizers). TUNER_TEST_OPT is appended to the test sources' flags (the last -O wins): -O0 by
# default (scripts/sanitize.sh sets it too, so that a reused folder cannot keep another value);
# empty compiles the tests as the rest. Left at the build type's level: the two test files that
# instantiate the kernel's templates themselves (unoptimised, that kernel would slow the tests).
set(TUNER_TEST_OPT "-O0" CACHE STRING
    "Extra flags for the test sources (tests/test_*.cpp, tests/e2e_*.cpp), e.g. -O1; empty: none")
if(TUNER_TEST_OPT)
  set(tuner_test_opt_sources ${UNIT_TEST_SOURCES} ${E2E_TEST_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/e2e_support.cpp)
  list(REMOVE_ITEM tuner_test_opt_sources ${CMAKE_CURRENT_SOURCE_DIR}/test_batch_rollout.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/test_sensor.cpp)
  separate_arguments(tuner_test_opt_flags UNIX_COMMAND "${TUNER_TEST_OPT}")
  set_source_files_properties(${tuner_test_opt_sources} PROPERTIES COMPILE_OPTIONS "${tuner_test_opt_flags}")
endif()

add_executable(unit_tests ${UNIT_TEST_SOURCES})
target_link_libraries(unit_tests PRIVATE tuner_pareto tuner_export tuner_service tuner_reproduce tuner_suite tuner_tuning tuner_core tuner_optimizers GTest::gtest_main
                      NLopt::nlopt nlohmann_json::nlohmann_json)
target_compile_definitions(unit_tests PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(unit_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

if(E2E_TEST_SOURCES)
  add_executable(e2e_tests ${E2E_TEST_SOURCES} e2e_support.cpp)
  target_link_libraries(e2e_tests PRIVATE GTest::gtest_main nlohmann_json::nlohmann_json fmt::fmt)
  target_compile_definitions(e2e_tests PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             TUNER_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  add_dependencies(e2e_tests simulate tuner tuner-service compare)
  if(WITH_MPI)  # the MPI build keeps the service inside tuner (apps/CMakeLists.txt)
    target_compile_definitions(e2e_tests PRIVATE TUNER_SERVICE_IN_TUNER=1)
  endif()
  # A pagmo plug-in of "another build", for tests/e2e_plugin.cpp.
  add_library(fake_pagmo_plugin MODULE fake_pagmo_plugin.cpp)
  target_include_directories(fake_pagmo_plugin PRIVATE ${PROJECT_SOURCE_DIR})
  set_target_properties(fake_pagmo_plugin PROPERTIES PREFIX "")
  target_compile_definitions(e2e_tests PRIVATE TUNER_FAKE_PLUGIN="$<TARGET_FILE:fake_pagmo_plugin>"
                             TUNER_REAL_PLUGIN="$<TARGET_FILE:tuner_pagmo>")
  add_dependencies(e2e_tests fake_pagmo_plugin)
  # The service's tests (e2e_serve*.cpp) talk HTTP (cpp-httplib) and read the job store (SQLite).
  find_package(SQLite3 REQUIRED)
  target_link_libraries(e2e_tests PRIVATE PkgConfig::CPP_HTTPLIB SQLite::SQLite3 Threads::Threads)
  gtest_discover_tests(e2e_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS e2e)
endif()

# An independent implementation of docs/model.md and docs/scenarios.md in pure Python checks the
# C++ simulator on every canonical scenario, controller and mode and on sensor scenarios
# (docs/model.md §9.3's tolerance classes), after its own analytic self-test. It runs its cases
# in two worker processes.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND)
  add_test(NAME spec_reference_crosscheck
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/reference/check_simulate.py
                   --simulate $<TARGET_FILE:simulate> --scenarios ${PROJECT_SOURCE_DIR}/data/scenarios)
  set_tests_properties(spec_reference_crosscheck PROPERTIES LABELS reference TIMEOUT 600 PROCESSORS 2)
endif()

# The dashboard of `tuner serve`, end to end in headless Chromium (playwright-core from npm,
# installed by scripts/setup.sh into tests/serve/node_modules). Exit 77 (skipped) when Chromium or
# the npm packages are missing. The screenshot is kept in build/test-artifacts/.
find_program(NODE_EXECUTABLE node)
if(NODE_EXECUTABLE)
  add_test(NAME serve_dashboard_browser
           COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/serve/dashboard.test.mjs
                   --tuner $<TARGET_FILE:tuner> --artifacts ${CMAKE_BINARY_DIR}/test-artifacts)
  set_tests_properties(serve_dashboard_browser PROPERTIES LABELS e2e TIMEOUT 180 SKIP_RETURN_CODE 77)
endif()

# pagmo is loaded only when a pagmo method is used (plugin/, README: start-up): no program, test
# binary or Python module has libpagmo or libboost_serialization as NEEDED; the plug-in has
# (the check's positive control).
find_program(READELF_EXECUTABLE readelf)
if(READELF_EXECUTABLE)
  set(tuner_no_pagmo $<TARGET_FILE:tuner> $<TARGET_FILE:tuner-service> $<TARGET_FILE:compare>
      $<TARGET_FILE:simulate> $<TARGET_FILE:unit_tests>)
  if(TARGET e2e_tests)
    list(APPEND tuner_no_pagmo $<TARGET_FILE:e2e_tests>)
  endif()
  if(TARGET pendulum_tuner)
    list(APPEND tuner_no_pagmo $<TARGET_FILE:pendulum_tuner>)
  endif()
  add_test(NAME no_pagmo_needed
           COMMAND ${CMAKE_COMMAND} -DREADELF=${READELF_EXECUTABLE}
                   "-DWITHOUT=${tuner_no_pagmo}" -DWITH=$<TARGET_FILE:tuner_pagmo>
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_needed.cmake)
  set_tests_properties(no_pagmo_needed PROPERTIES LABELS unit)
  # tuner without the service's libraries (apps/CMakeLists.txt; the MPI build keeps them in
  # tuner); tuner-service, which has them, is the positive control.
  if(NOT WITH_MPI)
    add_test(NAME no_service_libraries_in_tuner
             COMMAND ${CMAKE_COMMAND} -DREADELF=${READELF_EXECUTABLE}
                     -DWITHOUT=$<TARGET_FILE:tuner> -DWITH=$<TARGET_FILE:tuner-service>
                     "-DFORBID=libcpp-httplib|libsqlite3|libssl|libcrypto"
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/check_needed.cmake)
    set_tests_properties(no_service_libraries_in_tuner PROPERTIES LABELS unit)
  endif()
endif()

# The install: `cmake --install` into a staging prefix under the build folder, the prefix moved,
# the installed simulate run on its installed data, and a consumer project (tests/install/consumer)
# configured and built against the package and run. Not in the sanitizer and fuzz builds (the
# consumer would need their flags to link the instrumented libraries).
if(NOT TUNER_SANITIZE AND NOT TUNER_FUZZ)
  add_test(NAME install_consumer
           COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR}
                   -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DSTAGE=${CMAKE_BINARY_DIR}/install-test
                   -DCXX=${CMAKE_CXX_COMPILER} -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/install/check_install.cmake)
  set_tests_properties(install_consumer PROPERTIES LABELS install TIMEOUT 300)
endif()

# The MPI build's tests (-DWITH_MPI=ON): `mpirun -np N tuner|compare` against one process, and the
# failure protocol. One mpirun at a time (RUN_SERIAL): they oversubscribe the cores already.
if(WITH_MPI)
  add_executable(mpi_tests mpi/mpi_e2e.cpp e2e_support.cpp)
  target_include_directories(mpi_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(mpi_tests PRIVATE tuner_mpi GTest::gtest_main nlohmann_json::nlohmann_json fmt::fmt)
  target_compile_definitions(mpi_tests PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             TUNER_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
                             TUNER_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  add_dependencies(mpi_tests tuner compare)
  gtest_discover_tests(mpi_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS mpi RUN_SERIAL TRUE)

  # Across test hosts (label mpi-hosts): tests/mpi/hosts.sh makes three hosts as network
  # namespaces joined over TCP, plus a Slurm cluster of them, runs mpi_hosts_tests there and
  # removes them on every exit; exit 77 (skipped) where namespaces cannot be made (not root).
  add_executable(mpi_hosts_tests mpi/hosts_e2e.cpp e2e_support.cpp)
  target_include_directories(mpi_hosts_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(mpi_hosts_tests PRIVATE GTest::gtest_main nlohmann_json::nlohmann_json fmt::fmt)
  target_compile_definitions(mpi_hosts_tests PRIVATE TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             TUNER_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  add_dependencies(mpi_hosts_tests tuner compare)
  add_dependencies(mpi_tests mpi_hosts_tests)
  add_test(NAME mpi_hosts
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi/hosts.sh --hosts 3 --slurm --deadline 240
                   -- $<TARGET_FILE:mpi_hosts_tests>)
  set_tests_properties(mpi_hosts PROPERTIES LABELS "mpi;mpi-hosts" SKIP_RETURN_CODE 77 TIMEOUT 300
                       RUN_SERIAL TRUE)
endif()

# The Python module (python/): its pytest tests against `simulate --json` and `tuner --json`, bit
# for bit, and on bad arrays. Exit 77 (skipped, with the reason) when the module was not built or
# NumPy, SciPy or pytest are missing. Not in the sanitizer and fuzz builds (no module there).
if(Python3_FOUND AND NOT TUNER_SANITIZE AND NOT TUNER_FUZZ)
  add_test(NAME python_module
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/python/run_tests.py
                   ${CMAKE_BINARY_DIR}/python ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${PROJECT_SOURCE_DIR})
  set_tests_properties(python_module PROPERTIES LABELS python TIMEOUT 300 SKIP_RETURN_CODE 77
                       PROCESSORS 2)
endif()
