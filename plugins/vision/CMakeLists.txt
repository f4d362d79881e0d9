add_subdirectory(eye)
