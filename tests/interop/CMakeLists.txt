# A client of handeyed on another DDS vendor: eProsima Fast DDS 2.9 with
# types from fastddsgen (Debian's fastddsgen and libfastrtps-dev; tools/setup
# installs them). Built and tested only where both are found.
find_program(HANDEYE_FASTDDSGEN fastddsgen)
find_package(fastrtps QUIET)
if(NOT HANDEYE_FASTDDSGEN OR NOT fastrtps_FOUND)
  message(STATUS "handeye: no fastddsgen or Fast DDS: the Fast DDS client test is not built")
  return()
endif()
set(_gen "${CMAKE_CURRENT_BINARY_DIR}/fastdds")
set(_gen_files ${_gen}/handeye.cxx ${_gen}/handeye.h ${_gen}/handeyePubSubTypes.cxx
  ${_gen}/handeyePubSubTypes.h)
# Plain types (no -typeobject: Cyclone 0.10 drops every endpoint of a
# participant that sends Fast DDS's type objects).
add_custom_command(OUTPUT ${_gen_files}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_gen}
  COMMAND ${HANDEYE_FASTDDSGEN} -replace -d ${_gen} ${PROJECT_SOURCE_DIR}/idl/handeye.idl >/dev/null
  DEPENDS ${PROJECT_SOURCE_DIR}/idl/handeye.idl
  COMMENT "fastddsgen idl/handeye.idl")
add_executable(fastdds_client fastdds_client.cpp ${_gen}/handeye.cxx ${_gen}/handeyePubSubTypes.cxx)
target_include_directories(fastdds_client PRIVATE ${_gen})
target_link_libraries(fastdds_client PRIVATE fastrtps fastcdr)
add_test(NAME fastdds_client
  COMMAND python3 ${PROJECT_SOURCE_DIR}/tests/tools/fastdds_client_test.py
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${PROJECT_SOURCE_DIR})
set_tests_properties(fastdds_client PROPERTIES TIMEOUT 180)

# The same client with -typeobject types: Cyclone drops its endpoints, and
# the daemon tells of a participant that matches nothing (the test's check).
set(_gen_to "${CMAKE_CURRENT_BINARY_DIR}/fastdds_typeobject")
set(_gen_to_files ${_gen_to}/handeye.cxx ${_gen_to}/handeyePubSubTypes.cxx ${_gen_to}/handeyeTypeObject.cxx)
add_custom_command(OUTPUT ${_gen_to_files}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_gen_to}
  COMMAND ${HANDEYE_FASTDDSGEN} -typeobject -replace -d ${_gen_to} ${PROJECT_SOURCE_DIR}/idl/handeye.idl >/dev/null
  DEPENDS ${PROJECT_SOURCE_DIR}/idl/handeye.idl
  COMMENT "fastddsgen -typeobject idl/handeye.idl")
add_executable(fastdds_client_typeobject fastdds_client.cpp ${_gen_to_files})
target_include_directories(fastdds_client_typeobject PRIVATE ${_gen_to})
target_link_libraries(fastdds_client_typeobject PRIVATE fastrtps fastcdr)
add_dependencies(fastdds_client fastdds_client_typeobject)
