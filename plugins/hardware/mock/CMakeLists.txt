handeye_add_plugin(mock_hardware SOURCES mock_hardware.cpp)
target_compile_options(mock_hardware PRIVATE ${HANDEYE_WARNINGS})
