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
  find_package(Eigen3 3.4 CONFIG REQUIRED NO_MODULE)
endif()
message(STATUS "previo: Eigen ${Eigen3_VERSION} from ${Eigen3_DIR}")
