cmake_minimum_required(VERSION 3.18)
project(previo VERSION 0.1.0 LANGUAGES CXX)

option(PREVIO_BUILD_PYTHON "Build the Python extension (nanobind)" OFF)
option(PREVIO_BUILD_TESTS "Build the GoogleTest unit tests" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()

include(cmake/FindEigenAnywhere.cmake)

if(PREVIO_BUILD_TESTS)
  enable_testing()
endif()
add_subdirectory(cpp)

if(PREVIO_BUILD_PYTHON)
  add_subdirectory(python)
endif()
