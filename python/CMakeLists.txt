# The Python module `pendulum_tuner` (README "Python"): the library, not the command line, through
# pybind11 (Debian's pybind11-dev, which scripts/setup.sh installs). Built when pybind11 and the
# Python headers are found; never in the sanitizer and fuzz builds (a module loaded into a python3
# built without ASan cannot run under it).
#
# The interpreter: the one given (-DPython3_EXECUTABLE=...), else the first python3 on the PATH
# that has NumPy, else the system's /usr/bin/python3 when it has (Debian's python3-numpy, which
# scripts/setup.sh installs, is for the system's python3; a pyenv or venv python3 first on the
# PATH may lack it).
if(NOT Python3_EXECUTABLE)
  find_program(tuner_path_python3 NAMES python3)
  foreach(candidate ${tuner_path_python3} /usr/bin/python3)
    if(EXISTS "${candidate}")
      execute_process(COMMAND "${candidate}" -c "import numpy" RESULT_VARIABLE tuner_numpy_rc
                      OUTPUT_QUIET ERROR_QUIET)
      if(tuner_numpy_rc EQUAL 0)
        set(Python3_EXECUTABLE "${candidate}" CACHE FILEPATH "the Python 3 interpreter")
        break()
      endif()
    endif()
  endforeach()
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
if(Python3_Development.Module_FOUND)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
if(NOT pybind11_FOUND)
  message(STATUS "pendulum_tuner Python module: not built (pybind11 or the Python headers missing)")
  set(TUNER_PYTHON_MODULE OFF PARENT_SCOPE)
  return()
endif()

# A shared object links only position-independent code: the libraries under the module compile
# with -fPIC (a small cost in the programs, none in the results).
set_target_properties(tuner_core tuner_optimizers tuner_tuning tuner_app_common
                      PROPERTIES POSITION_INDEPENDENT_CODE ON)
foreach(kernel tuner_core_avx2 tuner_core_avx512)
  if(TARGET ${kernel})
    set_target_properties(${kernel} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  endif()
endforeach()

# NO_EXTRAS: no link-time optimisation (its serial LTRANS warning, and a slower link).
pybind11_add_module(pendulum_tuner MODULE NO_EXTRAS pendulum_tuner.cpp)
target_link_libraries(pendulum_tuner PRIVATE tuner_tuning)
# Shipped scenario names: the source tree's data/ for the module in this build folder, else the
# install's share folder relative to the module (PREFIX/lib/pendulum-tuner/python).
target_compile_definitions(pendulum_tuner PRIVATE
  TUNER_SOURCE_DIR="${PROJECT_SOURCE_DIR}" TUNER_MODULE_BUILD_DIR="${CMAKE_BINARY_DIR}/python")
set_target_properties(pendulum_tuner PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
include(GNUInstallDirs)
install(TARGETS pendulum_tuner LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/pendulum-tuner/python)
set(TUNER_PYTHON_MODULE ON PARENT_SCOPE)
