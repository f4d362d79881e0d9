# Paper A's eye and thesis B's vision: colour salience, 3-D, the retina-like
# visual system and its saccade map (a static library the plugin, the tools
# and the tests share).
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc video imgcodecs)
add_library(handeye_vision STATIC salience.cpp retina.cpp eye.cpp hand_tracker.cpp overlay.cpp)
target_include_directories(handeye_vision PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(handeye_vision PUBLIC handeye::sdk opencv_core opencv_imgproc opencv_video opencv_imgcodecs)
target_include_directories(handeye_vision SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_compile_options(handeye_vision PRIVATE ${HANDEYE_WARNINGS})
set_target_properties(handeye_vision PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
                                                POSITION_INDEPENDENT_CODE ON)

handeye_add_plugin(eye SOURCES eye_plugin.cpp)
target_link_libraries(eye PRIVATE handeye_vision)
target_compile_options(eye PRIVATE ${HANDEYE_WARNINGS})
