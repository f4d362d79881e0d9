# Incremental sparse spectrum GP regression: the model (a static library the
# plugin and the tests share) and the `issgpr` learner plugin.
add_library(handeye_issgpr STATIC issgpr_model.cpp)
target_include_directories(handeye_issgpr PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(handeye_issgpr PUBLIC handeye::sdk)
target_compile_options(handeye_issgpr PRIVATE ${HANDEYE_WARNINGS})
set_target_properties(handeye_issgpr PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                                                POSITION_INDEPENDENT_CODE ON)

handeye_add_plugin(issgpr SOURCES issgpr_plugin.cpp)
target_link_libraries(issgpr PRIVATE handeye_issgpr)
target_compile_options(issgpr PRIVATE ${HANDEYE_WARNINGS})
