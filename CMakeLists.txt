cmake_minimum_required(VERSION 3.25)
project(powdem VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(POWDEM_BUILD_TESTS "Build the test suite" ON)
option(POWDEM_BUILD_BENCH "Build the benchmarks" ON)

# All third-party dependencies are resolved here, in one place (Debian 12 packages).
include(cmake/Dependencies.cmake)
include(cmake/Options.cmake)

add_subdirectory(common)
add_subdirectory(server)
add_subdirectory(worker)
add_subdirectory(client)

# systemd units and their environment file (deploy/systemd), ExecStart at the install prefix.
install(CODE "set(POWDEM_UNITS_STAGE \"${CMAKE_BINARY_DIR}/deploy-systemd\")")
install(SCRIPT deploy/systemd/install-units.cmake)

if(POWDEM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(POWDEM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# The coordinator and the client's query commands never reach the engine (docs/SERVICE.md).
include(cmake/EngineFree.cmake)
powdem_assert_engine_free(powdemd powdem_server powdem_client powdem_io powdem_daemon powdem_proto)
