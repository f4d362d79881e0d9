# Servo controllers: the common driver (serial port, joint calibration, the
# device thread) as a library that tests, tools and the bench use, and the
# `ssc32` and `maestro` plugins around it.
add_library(handeye_servo STATIC protocol.cpp serial_port.cpp servo_config.cpp servo_hardware.cpp)
target_include_directories(handeye_servo PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(handeye_servo PUBLIC handeye::sdk Threads::Threads)
target_compile_options(handeye_servo PRIVATE ${HANDEYE_WARNINGS})
set_target_properties(handeye_servo PROPERTIES POSITION_INDEPENDENT_CODE ON
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

foreach(p ssc32 maestro)
  handeye_add_plugin(${p} SOURCES ${p}_plugin.cpp)
  target_link_libraries(${p} PRIVATE handeye_servo)
  target_compile_options(${p} PRIVATE ${HANDEYE_WARNINGS})
endforeach()
