cmake_minimum_required(VERSION 3.25)
project(handeye VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)

option(HANDEYE_BUILD_TESTS "Build the test suite" ON)
option(HANDEYE_WERROR "Treat warnings as errors" ON)
set(HANDEYE_SANITIZE "" CACHE STRING "Sanitizer build: address, undefined, thread or empty")
option(HANDEYE_FUZZ "Build the libFuzzer targets (clang; tools/fuzz)" OFF)
# FHS places, whatever the prefix: the service reads /etc/handeye and keeps
# its models and samples in /var/lib/handeye.
set(HANDEYE_CONFIG_DIR "/etc/handeye" CACHE PATH "Where the daemon's configuration is installed")
set(HANDEYE_STATE_DIR "/var/lib/handeye" CACHE PATH "The daemon's state directory")

# The build tree mirrors the install layout, so the daemon finds its plugins
# relative to its own executable in both.
set(HANDEYE_PLUGIN_SUBDIR "${CMAKE_INSTALL_LIBDIR}/handeye/plugins")
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/lib")
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/lib")
set(HANDEYE_PLUGIN_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/${HANDEYE_PLUGIN_SUBDIR}")

set(HANDEYE_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(HANDEYE_WERROR)
  list(APPEND HANDEYE_WARNINGS -Werror)
endif()

if(HANDEYE_SANITIZE)
  # -O1 and line tables only: a report still names file and line, and the
  # build takes a third of the time -O3 -g does (Eigen and OpenCV code under
  # ASan + UBSan is slow to compile). These come after the build type's -O3.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    set(HANDEYE_SANITIZE_DEBUG -gline-tables-only)
  else()
    set(HANDEYE_SANITIZE_DEBUG -g1)
  endif()
  add_compile_options(-fsanitize=${HANDEYE_SANITIZE} -fno-omit-frame-pointer -O1 ${HANDEYE_SANITIZE_DEBUG})
  add_link_options(-fsanitize=${HANDEYE_SANITIZE})
  if(HANDEYE_SANITIZE MATCHES "address")
    # One name for gcc's __SANITIZE_ADDRESS__ and clang's __has_feature.
    add_compile_definitions(HANDEYE_ADDRESS_SANITIZER=1)
  endif()
  if(HANDEYE_SANITIZE MATCHES "undefined")
    # A report is a failure, not a line in the log.
    add_compile_options(-fno-sanitize-recover=undefined)
  endif()
endif()
if(HANDEYE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "HANDEYE_FUZZ needs clang (CXX=clang++)")
  endif()
  # Coverage for libFuzzer everywhere, with ASan and UBSan; the targets link
  # the fuzzer's main (tests/fuzz).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

find_package(Threads REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CycloneDDS 0.10 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

include(cmake/HandeyePlugin.cmake)

add_subdirectory(idl)
add_subdirectory(core)
add_subdirectory(plugins)
add_subdirectory(tools)

if(HANDEYE_FUZZ)
  add_subdirectory(tests/fuzz)
elseif(HANDEYE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Configuration and service files.
install(FILES etc/handeyed.yaml etc/cyclonedds.xml etc/cyclonedds-lan.xml etc/cyclonedds-lan-unicast.xml DESTINATION ${HANDEYE_CONFIG_DIR} COMPONENT config)
install(DIRECTORY etc/worlds DESTINATION ${HANDEYE_CONFIG_DIR} COMPONENT config)
configure_file(systemd/handeyed.service.in "${CMAKE_BINARY_DIR}/systemd/handeyed.service" @ONLY)
install(FILES "${CMAKE_BINARY_DIR}/systemd/handeyed.service" DESTINATION lib/systemd/system COMPONENT config)
install(FILES systemd/handeye.sysusers DESTINATION lib/sysusers.d RENAME handeye.conf COMPONENT config)
install(DIRECTORY DESTINATION ${HANDEYE_STATE_DIR} COMPONENT config)
