add_subdirectory(emulators)

# Every program parses its arguments with CLI11 and writes its JSON with
# nlohmann-json (tools/common/cli.hpp); handeyed too (core/src/main.cpp).
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 2 REQUIRED)
add_library(handeye_cli INTERFACE)
target_include_directories(handeye_cli INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(handeye_cli INTERFACE nlohmann_json::nlohmann_json CLI11::CLI11)

find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs)
add_executable(handeye-bench bench/bench_main.cpp bench/bench_executive.cpp bench/bench_sim.cpp
  bench/bench_learner.cpp bench/bench_vision.cpp bench/bench_dds.cpp bench/bench_behaviours.cpp
  bench/bench_servo.cpp bench/bench_camera.cpp bench/bench_reachability.cpp)
target_link_libraries(handeye-bench PRIVATE handeye_core handeye_sim handeye_vision handeye_servo
  handeye_emulators handeye_camera opencv_core opencv_imgcodecs handeye_cli)
target_compile_definitions(handeye-bench PRIVATE HANDEYE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_options(handeye-bench PRIVATE ${HANDEYE_WARNINGS})
target_include_directories(handeye-bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
  ${PROJECT_SOURCE_DIR}/plugins/behaviour/coordination)
install(TARGETS handeye-bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)

add_executable(handeye-learn learn/learn_main.cpp)
target_link_libraries(handeye-learn PRIVATE handeye_core handeye_cli)
target_compile_options(handeye-learn PRIVATE ${HANDEYE_WARNINGS})
install(TARGETS handeye-learn RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)

add_executable(handeye cli/handeye_main.cpp)
target_link_libraries(handeye PRIVATE handeye::sdk handeye::client handeye_cli)
# Installed beside libhandeye-client wherever the prefix is (no ldconfig needed).
set_target_properties(handeye PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
target_compile_definitions(handeye PRIVATE HANDEYE_SYSCONF_DIR="${HANDEYE_CONFIG_DIR}")
target_compile_options(handeye PRIVATE ${HANDEYE_WARNINGS})
target_include_directories(handeye PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
install(TARGETS handeye RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)

# The live view in the browser: a DDS client serving one page (tools/view).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_executable(handeye-view view/view_main.cpp)
target_link_libraries(handeye-view PRIVATE handeye::sdk handeye::client handeye_cli PkgConfig::HTTPLIB)
set_target_properties(handeye-view PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
target_compile_definitions(handeye-view PRIVATE HANDEYE_SYSCONF_DIR="${HANDEYE_CONFIG_DIR}"
  HANDEYE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_options(handeye-view PRIVATE ${HANDEYE_WARNINGS})
target_include_directories(handeye-view PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
install(TARGETS handeye-view RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
install(FILES view/web/index.html view/web/view.js view/web/view.css
  DESTINATION ${CMAKE_INSTALL_DATADIR}/handeye/view COMPONENT runtime)

# Paper A's experiment against a running daemon (also `handeye experiment`).
find_package(OpenCV 4 REQUIRED COMPONENTS core imgcodecs imgproc)
add_executable(handeye-experiment experiment/experiment_main.cpp experiment/client.cpp experiment/trial_daemon.cpp
  experiment/detour.cpp experiment/reaching.cpp)
target_link_libraries(handeye-experiment PRIVATE handeye_core handeye_idl CycloneDDS::ddsc handeye_sim handeye_cli
  handeye_vision opencv_core opencv_imgcodecs opencv_imgproc)
target_include_directories(handeye-experiment PRIVATE ${PROJECT_SOURCE_DIR}/idl ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(handeye-experiment PRIVATE HANDEYE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_options(handeye-experiment PRIVATE ${HANDEYE_WARNINGS})
install(TARGETS handeye-experiment RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)

# The soak: random valid and invalid commands at a daemon of its own (tools/soak).
add_executable(handeye-soak stress/soak_main.cpp)
target_link_libraries(handeye-soak PRIVATE handeye::sdk handeye_idl CycloneDDS::ddsc handeye_sim handeye_cli)
target_include_directories(handeye-soak PRIVATE ${PROJECT_SOURCE_DIR}/idl ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(handeye-soak PRIVATE HANDEYE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_compile_options(handeye-soak PRIVATE ${HANDEYE_WARNINGS})

# Commissioning a servo controller without the daemon (handeye-servo probe).
add_executable(handeye-servo servo/servo_main.cpp)
target_link_libraries(handeye-servo PRIVATE handeye_servo handeye_cli)
target_compile_options(handeye-servo PRIVATE ${HANDEYE_WARNINGS})
install(TARGETS handeye-servo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)

# The stereo pair's calibration file (uvc_stereo's `calibration:`).
add_executable(handeye-calibrate calibrate/calibrate_main.cpp)
target_link_libraries(handeye-calibrate PRIVATE handeye_camera handeye_cli)
target_compile_options(handeye-calibrate PRIVATE ${HANDEYE_WARNINGS})
install(TARGETS handeye-calibrate RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)

# DDS Security's files: the CA, the governance, and each identity's role
# (openssl does the cryptography). Copied beside the other tools.
configure_file(security/handeye-security ${CMAKE_BINARY_DIR}/bin/handeye-security COPYONLY)
install(PROGRAMS security/handeye-security DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)

# bash completion: one script, under each program's name (bash-completion
# loads it by the name being completed).
foreach(program handeye handeyed handeye-learn handeye-bench handeye-experiment handeye-view handeye-servo
    handeye-servo-emulator handeye-calibrate)
  install(FILES completion/handeye DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions
    RENAME ${program} COMPONENT runtime)
endforeach()
