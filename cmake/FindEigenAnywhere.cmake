# Eigen 3.4: a system or user-given Eigen first, else the one PyPI's cmeel-eigen put next to Python.
find_package(Eigen3 3.4 CONFIG QUIET NO_MODULE)
if(NOT Eigen3_FOUND)
  find_package(Python COMPONENTS Interpreter QUIET)
  if(Python_FOUND)
    execute_process(COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
                    OUTPUT_VARIABLE _cmeel_prefix OUTPUT_STRIP_TRAILING_WHITESPACE
                    RESULT_VARIABLE _cmeel_rc ERROR_QUIET)
    if(_cmeel_rc EQUAL 0)
      list(APPEND CMAKE_PREFIX_PATH "${_cmeel_prefix}")
    endif()
  endif()
  find_package(Eigen3 3.4 CONFIG QUIET NO_MODULE)
  if(NOT Eigen3_FOUND)
    message(FATAL_ERROR "previo: Eigen 3.4 not found. `pip install cmeel-eigen` (found through ${Python_EXECUTABLE}), "
                        "install a system Eigen (apt install libeigen3-dev), or give -DEigen3_DIR=<dir of Eigen3Config.cmake>.")
  endif()
endif()
message(STATUS "previo: Eigen ${Eigen3_VERSION} from ${Eigen3_DIR}")
