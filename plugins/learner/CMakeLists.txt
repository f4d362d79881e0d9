add_subdirectory(lwpr)
add_subdirectory(issgpr)
