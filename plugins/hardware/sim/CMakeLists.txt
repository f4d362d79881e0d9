# The simulated platform: a library (tests and tools use its ground truth
# directly) and the `sim` hardware plugin around it.
pkg_check_modules(CCD REQUIRED IMPORTED_TARGET ccd)

add_library(handeye_sim STATIC world.cpp kinematics.cpp contact.cpp renderer.cpp sim_robot.cpp)
target_include_directories(handeye_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(handeye_sim PUBLIC handeye::sdk Eigen3::Eigen yaml-cpp PRIVATE PkgConfig::CCD)
target_compile_options(handeye_sim PRIVATE ${HANDEYE_WARNINGS})
set_target_properties(handeye_sim PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

handeye_add_plugin(sim SOURCES sim_plugin.cpp)
target_link_libraries(sim PRIVATE handeye_sim)
target_compile_options(sim PRIVATE ${HANDEYE_WARNINGS})
