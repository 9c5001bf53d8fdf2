# A user's project embedding previo's C++ core (e.g. in a ROS node):
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=<previo install prefix>
cmake_minimum_required(VERSION 3.18)
project(previo_embed_example LANGUAGES CXX)
find_package(previo 0.1 REQUIRED)
add_executable(previo_embed_example main.cc)
target_link_libraries(previo_embed_example PRIVATE previo::core)
