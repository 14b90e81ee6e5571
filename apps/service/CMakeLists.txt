# The tuning service (`tuner serve`, `tuner submit/status/fetch`): cpp-httplib (Debian's
# libcpp-httplib-dev, a compiled library found through pkg-config) and SQLite. The dashboard's
# files (web/) are served from the source tree (or the installed prefix).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPP_HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
find_package(SQLite3 REQUIRED)
# The subcommands' option declarations alone (no cpp-httplib, no SQLite): what `tuner` links to
# parse them before it hands them over to `tuner-service` (apps/CMakeLists.txt).
add_library(tuner_service_options STATIC serve_options.cpp)
target_link_libraries(tuner_service_options PUBLIC tuner_tuning)
add_library(tuner_service STATIC serve.cpp serve_store.cpp serve_cli.cpp http_gate.cpp
            request_policy.cpp routes.cpp routes_jobs.cpp routes_events.cpp routes_info.cpp
            service.cpp views.cpp)
target_link_libraries(tuner_service PUBLIC tuner_service_options tuner_tuning PkgConfig::CPP_HTTPLIB SQLite::SQLite3
                      Threads::Threads)
