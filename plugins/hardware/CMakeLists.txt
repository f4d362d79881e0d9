add_subdirectory(mock)
add_subdirectory(sim)
add_subdirectory(servo)
add_subdirectory(uvc_stereo)
