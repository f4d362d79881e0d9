add_subdirectory(mock)
add_subdirectory(sim)
add_subdirectory(servo)
