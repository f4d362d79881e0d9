add_executable(handeye-bench bench/bench_main.cpp bench/bench_executive.cpp)
target_link_libraries(handeye-bench PRIVATE handeye_core)
target_compile_options(handeye-bench PRIVATE ${HANDEYE_WARNINGS})
install(TARGETS handeye-bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
