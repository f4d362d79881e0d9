# A program outside the tree, built against the installed client library.
cmake_minimum_required(VERSION 3.16)
project(handeye_example_client LANGUAGES CXX)
find_package(handeye 0.1 REQUIRED COMPONENTS client)
add_executable(reach_goal reach_goal.cpp)
target_link_libraries(reach_goal PRIVATE handeye::client)
