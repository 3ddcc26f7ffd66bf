# A program built against an installed ffr (tests/install/consumer_test.sh, docs/install.md).
cmake_minimum_required(VERSION 3.20)
project(ffr_consumer LANGUAGES CXX)
find_package(ffr 0.1 CONFIG REQUIRED)
add_executable(ffr_consumer main.cpp)
target_link_libraries(ffr_consumer PRIVATE ffr::runtime ffr::design)
