# handeye_add_plugin(<target> SOURCES <src>... [OUTPUT_DIRECTORY <dir>] [NO_INSTALL])
#
# Builds a handeye plugin: a MODULE library named <target>.so, hidden
# visibility, and a version script that exports only handeye_plugin_entry.
# Works in the handeye tree and, through find_package(handeye), out of tree.
set(HANDEYE_PLUGIN_VERSION_SCRIPT "${CMAKE_CURRENT_LIST_DIR}/handeye_plugin.map")

function(handeye_add_plugin target)
  cmake_parse_arguments(ARG "NO_INSTALL" "OUTPUT_DIRECTORY" "SOURCES" ${ARGN})
  add_library(${target} MODULE ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE handeye::sdk)
  set_target_properties(${target} PROPERTIES
    PREFIX ""
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    LINK_DEPENDS "${HANDEYE_PLUGIN_VERSION_SCRIPT}")
  target_link_options(${target} PRIVATE "-Wl,--version-script=${HANDEYE_PLUGIN_VERSION_SCRIPT}")
  # Every symbol resolved at link time, but in a clang sanitizer build, whose
  # static runtime lives in the executable that loads the plugin.
  if(NOT (HANDEYE_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang"))
    target_link_options(${target} PRIVATE "-Wl,--no-undefined")
  endif()
  if(ARG_OUTPUT_DIRECTORY)
    set_target_properties(${target} PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${ARG_OUTPUT_DIRECTORY}")
  elseif(DEFINED HANDEYE_PLUGIN_OUTPUT_DIRECTORY)
    set_target_properties(${target} PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${HANDEYE_PLUGIN_OUTPUT_DIRECTORY}")
  endif()
  if(NOT ARG_NO_INSTALL AND DEFINED HANDEYE_PLUGIN_SUBDIR)
    install(TARGETS ${target} LIBRARY DESTINATION "${HANDEYE_PLUGIN_SUBDIR}" COMPONENT runtime)
  endif()
endfunction()
