# The hand-eye behaviours: one plugin each, sharing coordination.hpp.
foreach(name babble reach stop_to_fixate gaze explore grasp)
  handeye_add_plugin(${name} SOURCES ${name}.cpp)
  target_compile_options(${name} PRIVATE ${HANDEYE_WARNINGS})
  target_link_libraries(${name} PRIVATE Eigen3::Eigen)
endforeach()
