# client: powdem, the command-line client.
# powdem_client holds every command that talks to a coordinator (submit, status, wait, jobs,
# workers, results, weibull, curves, cancel), `run` (which starts powdemd and powdem-worker
# child processes) and keygen: engine-free, like powdemd. Only `sim` runs a replica in this
# process, so only sim.cpp links the runner (and with it the scenes, the engine, OpenMP).
add_library(powdem_client STATIC src/connection.cpp src/commands.cpp src/pool.cpp src/keygen.cpp
  src/db_read.cpp src/report_data.cpp src/report.cpp src/report_common.cpp src/report_weibull.cpp
  src/report_curves.cpp src/report_sections.cpp src/report_scaling.cpp src/report_compact.cpp src/report_html.cpp src/report_cli.cpp
  src/study.cpp src/headline.cpp)
target_include_directories(powdem_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(powdem_client PUBLIC powdem_io powdem_proto powdem_options PRIVATE Threads::Threads powdem_warnings)

add_executable(powdem src/main.cpp src/sim.cpp)
target_link_libraries(powdem PRIVATE powdem_client powdem_runner CLI11::CLI11 powdem_options powdem_warnings)
# report/study: the database read-only, the study schema embedded (schemas/study.schema.json).
file(READ ${PROJECT_SOURCE_DIR}/schemas/study.schema.json POWDEM_STUDY_SCHEMA)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/schemas/study.schema.json)
configure_file(src/study_schema.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/study_schema.hpp @ONLY)
target_include_directories(powdem_client PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(powdem_client PRIVATE SQLite::SQLite3 valijson CLI11::CLI11)
install(TARGETS powdem RUNTIME DESTINATION bin)
