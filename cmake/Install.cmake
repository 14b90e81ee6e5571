# `cmake --install`: the programs, the shipped data (scenarios, the paper's tables, baselines),
# the comparison suites, the dashboard, the documentation, and the libraries `core` and
# `optimizers` with a CMake package (find_package(pendulum_tuner CONFIG), targets
# pendulum_tuner::core and pendulum_tuner::optimizers). The programs find their data relative to
# their own location (bin/ -> share/pendulum-tuner/, apps/common/app_common.cpp), so an install
# can be moved as a whole; a program run from the build tree reads the source tree instead.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(TUNER_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/pendulum-tuner)
set(TUNER_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/pendulum_tuner)
set(TUNER_INSTALL_INCLUDEDIR ${CMAKE_INSTALL_INCLUDEDIR}/pendulum_tuner)
set(TUNER_INSTALL_DOCDIR ${CMAKE_INSTALL_DATAROOTDIR}/doc/pendulum-tuner)

install(TARGETS simulate tuner tuner-service compare RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The pagmo plug-in (plugin/CMakeLists.txt installs it) goes to lib/pendulum-tuner/, found from
# the programs as ../lib/pendulum-tuner/ (optimizers/pagmo_loader.hpp).

install(DIRECTORY data/scenarios data/paper data/baselines benchmarks/suites
        DESTINATION ${TUNER_INSTALL_DATADIR})
# compare's fixed targets, found beside the scenarios' folder (apps/suite/suite.cpp).
install(FILES data/best_known.json DESTINATION ${TUNER_INSTALL_DATADIR})
install(FILES apps/service/web/index.html apps/service/web/app.js apps/service/web/app.css
        DESTINATION ${TUNER_INSTALL_DATADIR}/web)
# uPlot comes from npm (scripts/setup.sh runs `npm ci`); without it the dashboard shows no curve,
# as in the build tree.
install(FILES apps/service/web/node_modules/uplot/dist/uPlot.iife.min.js
              apps/service/web/node_modules/uplot/dist/uPlot.min.css
        DESTINATION ${TUNER_INSTALL_DATADIR}/web/node_modules/uplot/dist OPTIONAL)
install(FILES apps/service/web/node_modules/uplot/LICENSE
        DESTINATION ${TUNER_INSTALL_DATADIR}/web/node_modules/uplot OPTIONAL)
install(FILES README.md DESTINATION ${TUNER_INSTALL_DOCDIR})
install(DIRECTORY docs/ DESTINATION ${TUNER_INSTALL_DOCDIR}/docs)

# The libraries and their headers, included as "core/....hpp" and "optimizers/....hpp".
set_target_properties(tuner_core PROPERTIES EXPORT_NAME core OUTPUT_NAME pendulum_tuner_core)
set_target_properties(tuner_optimizers PROPERTIES EXPORT_NAME optimizers
                                                  OUTPUT_NAME pendulum_tuner_optimizers)
install(TARGETS tuner_core tuner_optimizers EXPORT pendulum_tuner_targets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY core/ DESTINATION ${TUNER_INSTALL_INCLUDEDIR}/core FILES_MATCHING PATTERN "*.hpp")
install(FILES ${PROJECT_BINARY_DIR}/generated/core/version.hpp
        DESTINATION ${TUNER_INSTALL_INCLUDEDIR}/core)
install(DIRECTORY optimizers/ DESTINATION ${TUNER_INSTALL_INCLUDEDIR}/optimizers
        FILES_MATCHING PATTERN "*.hpp")
install(EXPORT pendulum_tuner_targets NAMESPACE pendulum_tuner::
        FILE pendulum_tunerTargets.cmake DESTINATION ${TUNER_INSTALL_CMAKEDIR})
configure_package_config_file(cmake/pendulum_tunerConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/pendulum_tunerConfig.cmake
                              INSTALL_DESTINATION ${TUNER_INSTALL_CMAKEDIR}
                              PATH_VARS TUNER_INSTALL_PLUGINDIR)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/pendulum_tunerConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/pendulum_tunerConfig.cmake
              ${PROJECT_BINARY_DIR}/pendulum_tunerConfigVersion.cmake
        DESTINATION ${TUNER_INSTALL_CMAKEDIR})
