# libFuzzer targets (clang, -DHANDEYE_FUZZ=ON): what a user or a remote
# client hands the daemon as bytes. tools/fuzz builds and runs them, from
# the seed corpora in corpus/<name>.
set(HANDEYE_FUZZ_TARGETS config world lwpr_model lwpr_xml issgpr_model sample_store command_router)
foreach(t IN LISTS HANDEYE_FUZZ_TARGETS)
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_config PRIVATE handeye_core)
target_link_libraries(fuzz_world PRIVATE handeye_sim)
target_link_libraries(fuzz_lwpr_model PRIVATE handeye_lwpr)
target_link_libraries(fuzz_lwpr_xml PRIVATE handeye_lwpr)
target_link_libraries(fuzz_issgpr_model PRIVATE handeye_issgpr)
target_link_libraries(fuzz_sample_store PRIVATE handeye_core)
target_link_libraries(fuzz_command_router PRIVATE handeye_core)
