add_subdirectory(hardware)
add_subdirectory(behaviour)
add_subdirectory(learner)
add_subdirectory(vision)
