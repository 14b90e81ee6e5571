# The pagmo2 plug-in, tuner_pagmo.so (optimizers/pagmo_plugin.hpp): all the code that includes
# pagmo's headers (the pagmo:NAME optimisers, `tuner pareto`'s NSGA-II and MOEA/D), so that only
# this module has libpagmo (and libboost_serialization) as NEEDED, and the programs, the Python
# module and the tests load it with dlopen when a pagmo method is used (README: start-up).
# It calls no project code (the caller passes a table of function pointers), so it links no
# project library: nothing of theirs is duplicated in it, and nothing has to be exported.
add_library(tuner_pagmo MODULE entry.cpp pagmo_single.cpp pagmo_pareto.cpp)
target_include_directories(tuner_pagmo PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(tuner_pagmo PRIVATE Pagmo::pagmo fmt::fmt)
target_compile_definitions(tuner_pagmo PRIVATE TUNER_PLUGIN_BUILD_ID="${TUNER_PLUGIN_BUILD_ID}")
# Only the entry point is exported; no undefined symbol is left for the loader to find.
set_target_properties(tuner_pagmo PROPERTIES PREFIX "" CXX_VISIBILITY_PRESET hidden
                      VISIBILITY_INLINES_HIDDEN ON
                      LIBRARY_OUTPUT_DIRECTORY ${TUNER_PLUGIN_BUILD_DIR})
# (Not in the sanitizer builds: there the sanitizer runtime's symbols come from the program.)
if(NOT TUNER_SANITIZE AND NOT TUNER_FUZZ)
  target_link_options(tuner_pagmo PRIVATE -Wl,--no-undefined)
endif()
# Every binary that can make a pagmo optimiser gets the plug-in built with it.
add_dependencies(tuner_optimizers tuner_pagmo)
install(TARGETS tuner_pagmo LIBRARY DESTINATION ${TUNER_INSTALL_PLUGINDIR})

# Sanitizer builds: Eigen stops trusting glibc's malloc alignment when it sees AddressSanitizer
# (Eigen/src/Core/util/Memory.h, __SANITIZE_ADDRESS__) and then allocates with its hand-made
# aligned malloc. pagmo's Eigen matrices (cmaes keeps some) are then allocated in code inlined
# here and freed inside Debian's libpagmo, built without ASan, with plain free: a bad free
# (seen in CI: pagmo::cmaes::evolve). glibc's and ASan's malloc both return 16-byte aligned
# blocks on 64-bit Linux, which is all this module's Eigen needs (no -mavx flags here), so these
# files tell Eigen so and both sides agree again.
if(TUNER_SANITIZE MATCHES "address")
  target_compile_definitions(tuner_pagmo PRIVATE EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
