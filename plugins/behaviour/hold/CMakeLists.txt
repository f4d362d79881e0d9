handeye_add_plugin(hold SOURCES hold.cpp)
target_compile_options(hold PRIVATE ${HANDEYE_WARNINGS})
