# ctest's install_consumer test (cmake -P): installs the build into a staging prefix, moves the
# prefix (an install must not depend on where it was made, nor on the source tree), runs the
# installed `simulate` on its installed data, then configures, builds and runs
# tests/install/consumer against the moved prefix, and compares the two costs.
# Inputs: BUILD_DIR, SOURCE_DIR, STAGE (a scratch folder), CXX (the compiler), BUILD_TYPE.
cmake_minimum_required(VERSION 3.25)

function(run_step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}\n${err}")
  endif()
  set(step_out "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${STAGE})
run_step("cmake --install" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${STAGE}/made)
file(RENAME ${STAGE}/made ${STAGE}/prefix)
set(prefix ${STAGE}/prefix)

foreach(f bin/simulate bin/tuner bin/compare
          share/pendulum-tuner/scenarios/paper-nominal.json
          share/pendulum-tuner/scenarios/hardware-robust.json
          share/pendulum-tuner/paper/tables.json share/pendulum-tuner/baselines/ci.json
          share/pendulum-tuner/suites/ci.json share/pendulum-tuner/web/index.html
          share/doc/pendulum-tuner/docs/model.md lib/pendulum-tuner/tuner_pagmo.so
          include/pendulum_tuner/core/version.hpp include/pendulum_tuner/optimizers/optimizer.hpp
          lib/cmake/pendulum_tuner/pendulum_tunerConfig.cmake)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "the install has no ${f}")
  endif()
endforeach()

# The installed simulate finds its default scenario under the moved prefix.
run_step("installed simulate" ${prefix}/bin/simulate --controller stsmc
         --gains 6.8089,4.9999,3.7992 --json)
string(JSON simulate_cost GET "${step_out}" cost)
string(JSON simulate_scenario GET "${step_out}" scenario)
if(NOT simulate_scenario STREQUAL "paper-nominal")
  message(FATAL_ERROR "installed simulate ran '${simulate_scenario}', not paper-nominal")
endif()

# The installed tuner loads the moved install's pagmo plug-in (the loader's trace says which).
execute_process(COMMAND ${CMAKE_COMMAND} -E env LD_DEBUG=files ${prefix}/bin/tuner --algo
                pagmo:cmaes --controller smc --max-evals 60 --json
                RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE trace)
string(FIND "${trace}" "file=${prefix}/lib/pendulum-tuner/tuner_pagmo.so" at)
if(NOT rc EQUAL 0 OR at EQUAL -1)
  message(FATAL_ERROR
          "the installed tuner (${rc}) did not load ${prefix}/lib/pendulum-tuner/tuner_pagmo.so")
endif()

run_step("configure the consumer" ${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/install/consumer
         -B ${STAGE}/consumer -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_CXX_COMPILER=${CXX}
         -DCMAKE_BUILD_TYPE=${BUILD_TYPE})
run_step("build the consumer" ${CMAKE_COMMAND} --build ${STAGE}/consumer)
run_step("run the consumer" ${STAGE}/consumer/consumer
         ${prefix}/share/pendulum-tuner/scenarios/paper-nominal.json)
string(JSON consumer_cost GET "${step_out}" cost)
string(JSON consumer_version GET "${step_out}" version)
string(JSON consumer_plugin GET "${step_out}" pagmo_plugin)
if(NOT consumer_plugin STREQUAL "${prefix}/lib/pendulum-tuner/tuner_pagmo.so")
  message(FATAL_ERROR "the consumer loaded the pagmo plug-in '${consumer_plugin}', not the moved install's")
endif()
if(NOT consumer_cost STREQUAL simulate_cost)
  message(FATAL_ERROR "consumer cost ${consumer_cost} != installed simulate's ${simulate_cost}")
endif()
message(STATUS "install test: version ${consumer_version}, cost ${consumer_cost} in both")
file(REMOVE_RECURSE ${STAGE})
