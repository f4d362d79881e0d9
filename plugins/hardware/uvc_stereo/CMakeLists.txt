# Stereo cameras: calibration files, rectification and depth, frame sources
# (V4L2 devices, image sequences) and the uvc_stereo component, as a library
# that the plugin, handeye-calibrate, the bench and the tests share.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio)
add_library(handeye_camera STATIC calibration.cpp rectifier.cpp frame_source.cpp uvc_camera.cpp
  synthetic.cpp stereo_calibrator.cpp head_calibrator.cpp)
target_include_directories(handeye_camera PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(handeye_camera SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(handeye_camera PUBLIC handeye::sdk Eigen3::Eigen Threads::Threads
  opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_videoio)
target_compile_options(handeye_camera PRIVATE ${HANDEYE_WARNINGS})
set_target_properties(handeye_camera PROPERTIES POSITION_INDEPENDENT_CODE ON
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

handeye_add_plugin(uvc_stereo SOURCES uvc_stereo_plugin.cpp)
target_link_libraries(uvc_stereo PRIVATE handeye_camera)
target_compile_options(uvc_stereo PRIVATE ${HANDEYE_WARNINGS})
