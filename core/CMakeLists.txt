# --- The SDK: header-only, what plugin authors compile against -------------
file(GLOB HANDEYE_SDK_HEADERS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/include/handeye/*.hpp")
list(SORT HANDEYE_SDK_HEADERS)
# The SDK hash is over the headers' contents: a plugin compiled against other
# headers is refused by the loader, whatever the version numbers say.
set(_sdk_text "")
foreach(h IN LISTS HANDEYE_SDK_HEADERS)
  file(READ "${h}" _c)
  string(APPEND _sdk_text "${_c}")
endforeach()
string(SHA256 HANDEYE_SDK_HASH "${_sdk_text}")
string(SUBSTRING "${HANDEYE_SDK_HASH}" 0 16 HANDEYE_SDK_HASH)
# An edited SDK header re-runs the configuration, so the hash is never stale
# (a host and a plugin built across the edit would otherwise both carry the
# old one, and a changed vtable would go unnoticed).
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${HANDEYE_SDK_HEADERS})
set(HANDEYE_GENERATED_INCLUDE "${CMAKE_BINARY_DIR}/generated/include")
configure_file(sdk_fingerprint.hpp.in "${HANDEYE_GENERATED_INCLUDE}/handeye/sdk_fingerprint.hpp" @ONLY)

add_library(handeye_sdk INTERFACE)
add_library(handeye::sdk ALIAS handeye_sdk)
target_compile_features(handeye_sdk INTERFACE cxx_std_20)
target_include_directories(handeye_sdk INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${HANDEYE_GENERATED_INCLUDE}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(handeye_sdk INTERFACE Boost::headers Eigen3::Eigen)
set_target_properties(handeye_sdk PROPERTIES EXPORT_NAME sdk)

# --- The host ---------------------------------------------------------------
add_library(handeye_core STATIC
  src/command_router.cpp
  src/config.cpp
  src/control_loop.cpp
  src/csv.cpp
  src/dds_bridge.cpp
  src/dds_commands.cpp
  src/dds_manager.cpp
  src/dds_replies.cpp
  src/dds_state.cpp
  src/daemon.cpp
  src/executive.cpp
  src/histogram.cpp
  src/learner_plugin.cpp
  src/lifecycle.cpp
  src/log.cpp
  src/plugin_loader.cpp
  src/rt_setup.cpp
  src/saccade_file.cpp
  src/obstacle_map.cpp
  src/sample_store.cpp
  src/trainer.cpp
  src/vision_runner.cpp)
target_include_directories(handeye_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(handeye_core PUBLIC handeye::sdk yaml-cpp Threads::Threads ${CMAKE_DL_LIBS}
  handeye_idl CycloneDDS::ddsc
  PkgConfig::SYSTEMD)
target_compile_options(handeye_core PRIVATE ${HANDEYE_WARNINGS})
target_compile_definitions(handeye_core PUBLIC
  HANDEYE_VERSION="${PROJECT_VERSION}"
  HANDEYE_PLUGIN_SUBDIR="${HANDEYE_PLUGIN_SUBDIR}"
  HANDEYE_SYSCONF_CONFIG="${HANDEYE_CONFIG_DIR}/handeyed.yaml")

# --- The client library: handeyed's DDS interface as calls (handeye::client) --
add_library(handeye_client SHARED client/client.cpp)
add_library(handeye::client ALIAS handeye_client)
target_include_directories(handeye_client PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/client/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(handeye_client PUBLIC cxx_std_17)
# The generated types and Cyclone stay inside: the header has neither.
target_link_libraries(handeye_client PRIVATE handeye_idl CycloneDDS::ddsc Threads::Threads)
target_compile_definitions(handeye_client PRIVATE HANDEYE_CLIENT_SYSCONF_DIR="${HANDEYE_CONFIG_DIR}")
target_compile_options(handeye_client PRIVATE ${HANDEYE_WARNINGS})
set_target_properties(handeye_client PROPERTIES EXPORT_NAME client OUTPUT_NAME handeye-client
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
install(TARGETS handeye_client EXPORT handeyeClientTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT client)
# The programs that use it (handeye, handeye-view) are runtime: the shared
# library goes with them too (its development link stays in client).
install(TARGETS handeye_client LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT runtime NAMELINK_SKIP)
install(FILES client/include/handeye/client.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/handeye
  COMPONENT client)

add_executable(handeyed src/main.cpp)
target_link_libraries(handeyed PRIVATE handeye_core handeye_cli)
target_compile_options(handeyed PRIVATE ${HANDEYE_WARNINGS})
install(TARGETS handeyed RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)

# --- Install the SDK with a package config ----------------------------------
include(CMakePackageConfigHelpers)
install(FILES ${HANDEYE_SDK_HEADERS} "${HANDEYE_GENERATED_INCLUDE}/handeye/sdk_fingerprint.hpp"
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/handeye COMPONENT sdk)
install(TARGETS handeye_sdk EXPORT handeyeTargets COMPONENT sdk)
set(_cmake_dir "${CMAKE_INSTALL_LIBDIR}/cmake/handeye")
install(EXPORT handeyeTargets NAMESPACE handeye:: DESTINATION ${_cmake_dir} COMPONENT sdk)
install(EXPORT handeyeClientTargets NAMESPACE handeye:: DESTINATION ${_cmake_dir} COMPONENT client)
configure_package_config_file("${PROJECT_SOURCE_DIR}/cmake/handeyeConfig.cmake.in"
  "${CMAKE_BINARY_DIR}/cmake/handeyeConfig.cmake"
  INSTALL_DESTINATION ${_cmake_dir}
  PATH_VARS HANDEYE_PLUGIN_SUBDIR)
write_basic_package_version_file("${CMAKE_BINARY_DIR}/cmake/handeyeConfigVersion.cmake"
  COMPATIBILITY SameMajorVersion)
install(FILES "${CMAKE_BINARY_DIR}/cmake/handeyeConfig.cmake"
  "${CMAKE_BINARY_DIR}/cmake/handeyeConfigVersion.cmake"
  "${PROJECT_SOURCE_DIR}/cmake/HandeyePlugin.cmake"
  "${PROJECT_SOURCE_DIR}/cmake/handeye_plugin.map"
  DESTINATION ${_cmake_dir} COMPONENT sdk)
# A client-only install (cmake --install --component client) finds itself too.
install(FILES "${CMAKE_BINARY_DIR}/cmake/handeyeConfig.cmake"
  "${CMAKE_BINARY_DIR}/cmake/handeyeConfigVersion.cmake"
  DESTINATION ${_cmake_dir} COMPONENT client)
