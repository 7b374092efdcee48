add_executable(powdem-packing-probe packing_probe.cpp)
target_link_libraries(powdem-packing-probe PRIVATE powdem_scene powdem_options powdem_warnings)
