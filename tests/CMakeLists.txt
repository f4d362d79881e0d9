find_package(GTest REQUIRED)
include(GoogleTest)

set(HANDEYE_TEST_PLUGIN_DIR "${CMAKE_BINARY_DIR}/tests/plugins")
add_subdirectory(test_plugins)
add_subdirectory(interop)

add_library(handeye_test_support STATIC support/test_paths.cpp support/child_process.cpp
  support/plugin_component.cpp)
target_include_directories(handeye_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(handeye_test_support PUBLIC handeye_core GTest::gtest)
target_compile_definitions(handeye_test_support PUBLIC
  HANDEYE_TEST_PLUGIN_DIR="${HANDEYE_TEST_PLUGIN_DIR}"
  HANDEYE_PLUGIN_DIR="${HANDEYE_PLUGIN_OUTPUT_DIRECTORY}"
  HANDEYE_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
  HANDEYE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# handeye_add_test(<name> <sources>... [LIBS <libs>...] [PROPERTIES <ctest properties>...])
function(handeye_add_test name)
  cmake_parse_arguments(ARG "" "" "LIBS;PROPERTIES" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE handeye_test_support GTest::gtest_main ${ARG_LIBS})
  target_compile_options(${name} PRIVATE ${HANDEYE_WARNINGS})
  add_dependencies(${name} handeye_test_plugins mock_hardware hold sim lwpr issgpr eye handeyed)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 30
    PROPERTIES TIMEOUT 120 ${ARG_PROPERTIES})
  set_property(GLOBAL APPEND PROPERTY HANDEYE_GTEST_SUITES ${name})
endfunction()

handeye_add_test(channel_test core/channel_test.cpp)
handeye_add_test(histogram_test core/histogram_test.cpp)
handeye_add_test(params_test core/params_test.cpp)
handeye_add_test(config_test core/config_test.cpp)
handeye_add_test(csv_test core/csv_test.cpp)
handeye_add_test(plugin_loader_test core/plugin_loader_test.cpp)
handeye_add_test(lifecycle_test core/lifecycle_test.cpp)
handeye_add_test(executive_test core/executive_test.cpp)
handeye_add_test(control_loop_test core/control_loop_test.cpp)
handeye_add_test(limiter_test core/limiter_test.cpp)
handeye_add_test(head_history_test core/head_history_test.cpp)
handeye_add_test(command_router_test core/command_router_test.cpp)
handeye_add_test(dds_identity_test core/dds_identity_test.cpp)
# Each test runs a daemon on domain 5: one at a time.
handeye_add_test(client_test core/client_test.cpp LIBS handeye_client PROPERTIES RESOURCE_LOCK dds_domain_5)
# One daemon on domain 7 for the suite.
handeye_add_test(dds_contract_test core/dds_contract_test.cpp PROPERTIES RESOURCE_LOCK dds_domain_7)
handeye_add_test(daemon_test core/daemon_test.cpp)
handeye_add_test(trainer_test core/trainer_test.cpp)
handeye_add_test(daemon_network_test core/daemon_network_test.cpp)
handeye_add_test(saccade_file_test core/saccade_file_test.cpp)
handeye_add_test(obstacle_map_test core/obstacle_map_test.cpp)
handeye_add_test(daemon_vision_test core/daemon_vision_test.cpp LIBS handeye_sim handeye_camera handeye_vision)
add_dependencies(daemon_vision_test uvc_stereo)
handeye_add_test(handeyed_test core/handeyed_test.cpp)
add_dependencies(handeyed_test handeye-calibrate uvc_stereo ssc32 maestro)
handeye_add_test(mock_hardware_test plugins/hardware/mock/mock_hardware_test.cpp)
handeye_add_test(hold_test plugins/behaviour/hold/hold_test.cpp)
handeye_add_test(coordination_test plugins/behaviour/coordination/coordination_test.cpp
  LIBS handeye_sim handeye_vision)
target_include_directories(coordination_test PRIVATE ${PROJECT_SOURCE_DIR}/plugins/behaviour/coordination)
add_dependencies(coordination_test babble reach stop_to_fixate gaze explore grasp)
handeye_add_test(sim_test plugins/hardware/sim/sim_test.cpp LIBS handeye_sim)
handeye_add_test(servo_test plugins/hardware/servo/servo_test.cpp LIBS handeye_servo handeye_emulators)
handeye_add_test(uvc_stereo_test plugins/hardware/uvc_stereo/uvc_stereo_test.cpp LIBS handeye_camera)
handeye_add_test(lwpr_model_test plugins/learner/lwpr/lwpr_model_test.cpp LIBS handeye_lwpr)
handeye_add_test(lwpr_file_test plugins/learner/lwpr/lwpr_file_test.cpp LIBS handeye_lwpr)
handeye_add_test(lwpr_xml_test plugins/learner/lwpr/lwpr_xml_test.cpp LIBS handeye_lwpr)
handeye_add_test(issgpr_test plugins/learner/issgpr/issgpr_test.cpp LIBS handeye_issgpr Eigen3::Eigen)
handeye_add_test(eye_test plugins/vision/eye/eye_test.cpp LIBS handeye_vision handeye_sim)
# reach's flow_hand (header only) on the tracker's outline of rendered frames.
target_include_directories(eye_test PRIVATE ${PROJECT_SOURCE_DIR}/plugins/behaviour/coordination)
add_dependencies(sim_test sim)
add_dependencies(servo_test ssc32 maestro handeye-servo-emulator handeye-servo handeye)
# The allocation guard interposes malloc for the whole test binary, which a
# sanitizer build does itself.
if(NOT HANDEYE_SANITIZE)
  handeye_add_test(rt_path_test core/rt_path_test.cpp support/alloc_counter.cpp)
  target_include_directories(rt_path_test PRIVATE ${PROJECT_SOURCE_DIR}/tools)
  handeye_add_test(learner_rt_alloc_test core/learner_rt_alloc_test.cpp support/alloc_counter.cpp)
  handeye_add_test(eye_alloc_test plugins/vision/eye/eye_alloc_test.cpp support/alloc_counter.cpp
    LIBS handeye_vision handeye_sim)
  handeye_add_test(lwpr_alloc_test plugins/learner/lwpr/lwpr_alloc_test.cpp support/alloc_counter.cpp
    LIBS handeye_lwpr)
endif()

# Every GoogleTest binary, built by one target and listed one per line in
# gtest_suites.txt: what tools/test runs under AddressSanitizer + UBSan.
get_property(handeye_gtest_suites GLOBAL PROPERTY HANDEYE_GTEST_SUITES)
add_custom_target(gtest_suites)
add_dependencies(gtest_suites ${handeye_gtest_suites})
list(JOIN handeye_gtest_suites "\n" handeye_gtest_lines)
file(WRITE "${CMAKE_BINARY_DIR}/gtest_suites.txt" "${handeye_gtest_lines}\n")

# Out-of-tree plugin against the installed SDK.
add_test(NAME sdk_out_of_tree
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sdk/out_of_tree_test.sh
          ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/sdk/example_plugin ${CMAKE_COMMAND})
set_tests_properties(sdk_out_of_tree PROPERTIES TIMEOUT 300)
# The client library alone, installed and used by a program outside the tree.
add_test(NAME client_out_of_tree
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sdk/out_of_tree_client_test.sh
          ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/sdk/example_client ${CMAKE_SOURCE_DIR}
          ${CMAKE_COMMAND})
set_tests_properties(client_out_of_tree PROPERTIES TIMEOUT 300)
# Only handeye_plugin_entry is exported by the shipped plugins.
add_test(NAME plugin_exports
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/support/check_exports.sh ${HANDEYE_PLUGIN_OUTPUT_DIRECTORY})
# Static analysis with the repository's .clang-tidy (not in sanitizer builds,
# whose flags clang does not share).
if(NOT HANDEYE_SANITIZE)
  add_test(NAME clang_tidy
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/support/clang_tidy.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR})
  set_tests_properties(clang_tidy PROPERTIES TIMEOUT 1800)
endif()
add_test(NAME systemd_unit
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/support/verify_unit.sh
          ${CMAKE_BINARY_DIR}/systemd/handeyed.service ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
          ${CMAKE_INSTALL_FULL_BINDIR})
add_test(NAME bench_executive_json
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_executive_test.py
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/handeye-bench)
add_test(NAME bench_camera_json
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_camera_test.py $<TARGET_FILE:handeye-bench>)
set_tests_properties(bench_camera_json PROPERTIES TIMEOUT 300)
add_test(NAME bench_servo_json
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_servo_test.py $<TARGET_FILE:handeye-bench>)
add_test(NAME bench_sim_json
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_sim_test.py
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/handeye-bench)
add_test(NAME bench_learner_json
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_learner_test.py
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/handeye-bench)
add_test(NAME handeye_calibrate
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/calibrate_test.py $<TARGET_FILE:handeye-calibrate>)
add_test(NAME completion
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/completion_test.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR}
          ${CMAKE_COMMAND})
add_test(NAME handeye_learn
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/handeye_learn_test.py
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/handeye-learn ${HANDEYE_PLUGIN_OUTPUT_DIRECTORY}
          ${CMAKE_CURRENT_SOURCE_DIR}/data/lwpr)

# The 6-in/3-out hand-eye map (tests/data/handeye): its generator, and a check
# that the committed file is what the generator writes.
add_executable(make_handeye_map support/make_handeye_map.cpp)
target_link_libraries(make_handeye_map PRIVATE handeye_sim)
add_test(NAME handeye_map_data
  COMMAND bash -c "diff -q <($<TARGET_FILE:make_handeye_map> 1200 1) ${CMAKE_CURRENT_SOURCE_DIR}/data/handeye/handeye_map.csv"
)
add_test(NAME bench_vision_json
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_vision_test.py
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/handeye-bench)
add_test(NAME bench_behaviours_json
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_behaviours_test.py
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/handeye-bench)
set_tests_properties(bench_behaviours_json PROPERTIES TIMEOUT 300)

# DDS end to end: the real daemon (sim) and the real client, on loopback, on
# a domain of the test's own. Each suite draws from a range of its own, so
# that none collide under ctest -j (the offset in the range is from the pid):
#   behaviours 10-49, handeye_cli 50-89, bench_dds_json 90-129 (each d, d+1),
#   rt_path_test 130-149, fault_injection 150-169, soak 170-189,
#   handeye-bench dds by default 190-209, servo_daemon 210-229,
#   client_out_of_tree 231, fastdds_client 230, client_test 5-6, dds_contract_test 7,
#   view 8, readme_commands 9.
add_executable(dds_flood support/dds_flood.cpp)
target_link_libraries(dds_flood PRIVATE handeye::sdk handeye_idl CycloneDDS::ddsc)
add_test(NAME handeye_cli
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/handeye_cli_test.py
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${CMAKE_SOURCE_DIR})
set_tests_properties(handeye_cli PROPERTIES TIMEOUT 180)
# Every handeye command the README shows, on the shipped etc/handeyed.yaml.
add_test(NAME readme_commands
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/readme_commands_test.py
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${CMAKE_SOURCE_DIR})
set_tests_properties(readme_commands PROPERTIES TIMEOUT 400)
# handeye-view in Debian's chromium, headless (puppeteer-core under BUILD/browser, from tools/setup).
add_test(NAME view
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/view_test.py
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(view PROPERTIES TIMEOUT 240)
# Two hosts in network namespaces of the test's own, plain and with DDS
# Security (needs root; skipped, exit 77, without it).
add_test(NAME remote_dds
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/remote_dds_test.py
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${CMAKE_SOURCE_DIR})
set_tests_properties(remote_dds PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
add_test(NAME behaviours
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/behaviours_test.py
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${CMAKE_SOURCE_DIR})
set_tests_properties(behaviours PROPERTIES TIMEOUT 1500)
add_test(NAME bench_dds_json
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_dds_test.py ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/handeye-bench)
set_tests_properties(bench_dds_json PROPERTIES TIMEOUT 180)
# Faults against the real daemon: misbehaving plugins, hardware failing
# mid-motion, kill -9 during saves and sample appends, a full disk, a
# read-only state directory (needs root for its tmpfs mounts).
add_test(NAME fault_injection
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/fault_injection_test.py
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${CMAKE_SOURCE_DIR})
set_tests_properties(fault_injection PROPERTIES TIMEOUT 900)
# handeyed with the shipped robot configurations on an emulated SSC-32 and
# Maestro: unplug, SIGHUP and reconnect_s recovery, the fault in the status.
add_test(NAME servo_daemon
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/servo_daemon_test.py
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${CMAKE_SOURCE_DIR})
set_tests_properties(servo_daemon PROPERTIES TIMEOUT 300)
