add_subdirectory(mock)
add_subdirectory(sim)
