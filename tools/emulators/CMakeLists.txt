# Device emulators on pseudo-terminals: the servo controllers' (tests, the
# bench and handeye-servo-emulator for trying the plugins by hand).
add_library(handeye_emulators STATIC servo_emulator.cpp)
target_include_directories(handeye_emulators PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(handeye_emulators PUBLIC Threads::Threads util)
target_compile_options(handeye_emulators PRIVATE ${HANDEYE_WARNINGS})

add_executable(handeye-servo-emulator emulator_main.cpp)
target_link_libraries(handeye-servo-emulator PRIVATE handeye_emulators handeye_cli)
target_compile_options(handeye-servo-emulator PRIVATE ${HANDEYE_WARNINGS})
install(TARGETS handeye-servo-emulator RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
