add_subdirectory(lwpr)
