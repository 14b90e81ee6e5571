# A small project outside the tree that uses the installed package, as a user's would
# (tests/install/check_install.cmake configures, builds and runs it against a staged install).
cmake_minimum_required(VERSION 3.25)
project(pendulum_tuner_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(pendulum_tuner 0.1 CONFIG REQUIRED)

# The package must carry the no-fused-multiply-add rule to the code that includes its headers.
foreach(target pendulum_tuner::core pendulum_tuner::optimizers)
  get_target_property(options ${target} INTERFACE_COMPILE_OPTIONS)
  if(NOT "-ffp-contract=off" IN_LIST options)
    message(FATAL_ERROR "${target} does not require -ffp-contract=off (it has: ${options})")
  endif()
endforeach()

add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE pendulum_tuner::core pendulum_tuner::optimizers)
# The pagmo plug-in's place in the (possibly moved) install, from the package.
if(NOT EXISTS "${pendulum_tuner_PAGMO_PLUGIN}")
  message(FATAL_ERROR "pendulum_tuner_PAGMO_PLUGIN: no file ${pendulum_tuner_PAGMO_PLUGIN}")
endif()
target_compile_definitions(consumer PRIVATE PAGMO_PLUGIN="${pendulum_tuner_PAGMO_PLUGIN}")
