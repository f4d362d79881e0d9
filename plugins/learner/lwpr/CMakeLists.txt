# The LWPR algorithm (a static library the plugin, the tools and the tests
# share) and the `lwpr` learner plugin around it.
add_library(handeye_lwpr STATIC lwpr_model.cpp lwpr_file.cpp lwpr_xml.cpp)
target_include_directories(handeye_lwpr PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(handeye_lwpr PUBLIC handeye::sdk)
target_compile_options(handeye_lwpr PRIVATE ${HANDEYE_WARNINGS})
# The model's `#pragma GCC unroll` hints are for its fixed-size instantiations;
# Clang honours them where it can and warns where a loop's count is known only
# at run time (the general instantiation), which is no fault.
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  set_source_files_properties(lwpr_model.cpp PROPERTIES COMPILE_OPTIONS -Wno-pass-failed)
endif()
# The sanitizer and fuzzing builds compile the kernels once, for the
# baseline: the AVX set is the same source, and under Clang's ASan, UBSan
# and coverage each set (seven instantiations of every kernel) takes the
# compiler minutes. Public, so that every user of the header agrees.
if(HANDEYE_SANITIZE OR HANDEYE_FUZZ)
  target_compile_definitions(handeye_lwpr PUBLIC HANDEYE_LWPR_NO_AVX)
endif()
set_target_properties(handeye_lwpr PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                                              POSITION_INDEPENDENT_CODE ON)

handeye_add_plugin(lwpr SOURCES lwpr_plugin.cpp)
target_link_libraries(lwpr PRIVATE handeye_lwpr)
target_compile_options(lwpr PRIVATE ${HANDEYE_WARNINGS})
