# A tiny project that uses an installed dcoupling through find_package.
cmake_minimum_required(VERSION 3.25)
project(dcoupling_consumer LANGUAGES CXX)
find_package(dcoupling REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE dcoupling::dcoupling dcoupling::io)
