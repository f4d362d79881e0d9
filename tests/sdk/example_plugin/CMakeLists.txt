# A plugin built outside the handeye tree, against the installed SDK only.
cmake_minimum_required(VERSION 3.25)
project(handeye_example_plugin LANGUAGES CXX)
find_package(handeye 0.1 REQUIRED)
handeye_add_plugin(example_counter SOURCES example_counter.cpp
  OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/plugins)
handeye_add_plugin(example_nearest SOURCES example_nearest.cpp
  OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/plugins)
