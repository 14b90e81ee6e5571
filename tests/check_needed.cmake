# ctest's no_pagmo_needed (cmake -P): `readelf -d` of every file in WITHOUT must have no NEEDED
# entry for libpagmo or libboost_serialization, and WITH (the plug-in) must have libpagmo.
# Inputs: READELF, WITHOUT (a list), WITH; FORBID, a regular expression of libraries in place of
# pagmo's (no_service_libraries_in_tuner: WITH, tuner-service, must need one of them).
cmake_minimum_required(VERSION 3.25)
if(NOT DEFINED FORBID)
  set(FORBID "libpagmo|libboost_serialization")
endif()

function(needed_of file out)
  execute_process(COMMAND ${READELF} -d ${file} RESULT_VARIABLE rc OUTPUT_VARIABLE text
                  ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "readelf -d ${file} failed (${rc}): ${err}")
  endif()
  string(REGEX MATCHALL "\\(NEEDED\\)[^\n]*\\[[^]]*\\]" lines "${text}")
  set(${out} "${lines}" PARENT_SCOPE)
endfunction()

foreach(file IN LISTS WITHOUT)
  needed_of(${file} needed)
  if(NOT needed)
    message(FATAL_ERROR "${file}: no NEEDED entry at all (not a dynamic ELF file?)")
  endif()
  foreach(line IN LISTS needed)
    if(line MATCHES "${FORBID}")
      message(FATAL_ERROR "${file} needs what it must not (${FORBID}): ${line}")
    endif()
  endforeach()
  message(STATUS "${file}: none of ${FORBID} among ${needed}")
endforeach()
needed_of(${WITH} needed)
if(NOT needed MATCHES "${FORBID}")
  message(FATAL_ERROR "${WITH} (the positive control) needs none of ${FORBID}: ${needed}")
endif()
message(STATUS "${WITH}: ${needed}")
