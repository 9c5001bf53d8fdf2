# The C++ core: one static library, previo::core, with all layers.
file(GLOB_RECURSE PREVIO_CORE_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc")
add_library(previo_core STATIC ${PREVIO_CORE_SOURCES})
add_library(previo::core ALIAS previo_core)
set_target_properties(previo_core PROPERTIES EXPORT_NAME core OUTPUT_NAME previo_core)
target_include_directories(previo_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(previo_core PUBLIC Eigen3::Eigen)
target_compile_features(previo_core PUBLIC cxx_std_17)
option(PREVIO_NATIVE "Optimize for this machine's CPU (-march=native); not for wheels you distribute" OFF)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(previo_core PRIVATE -Wall -Wextra)
  if(PREVIO_NATIVE)
    target_compile_options(previo_core PUBLIC -march=native)
  endif()
endif()
# The Bayes tree's dense kernels a second time for AVX2 with FMA, chosen at run time when the CPU has
# them (graph/dense_elimination.h); Eigen is renamed in that object so that no inline function is
# shared with the baseline build.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  add_library(previo_dense_avx2 OBJECT src/graph/dense_elimination_kernel.cc)
  target_compile_options(previo_dense_avx2 PRIVATE -mavx2 -mfma)
  target_compile_definitions(previo_dense_avx2 PRIVATE PREVIO_DENSE_ISA=avx2 Eigen=previo_eigen_avx2)
  target_include_directories(previo_dense_avx2 PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(previo_dense_avx2 PRIVATE Eigen3::Eigen)
  target_compile_features(previo_dense_avx2 PRIVATE cxx_std_17)
  target_sources(previo_core PRIVATE $<TARGET_OBJECTS:previo_dense_avx2>)
  target_compile_definitions(previo_core PRIVATE PREVIO_DENSE_AVX2)
endif()

# The C++ core for projects that embed it (examples/embed): component `cpp`, which the wheel leaves out
# (pyproject.toml install.components); `cmake --install <build> --component cpp --prefix <dir>` installs
# it from any build, the wheel's included.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS previo_core EXPORT previoTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT cpp)
install(DIRECTORY include/previo DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT cpp)
install(EXPORT previoTargets NAMESPACE previo::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/previo COMPONENT cpp)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/previoConfig.cmake.in
        ${CMAKE_CURRENT_BINARY_DIR}/previoConfig.cmake
        INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/previo)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/previoConfigVersion.cmake
        COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/previoConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/previoConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/previo COMPONENT cpp)

if(PREVIO_BUILD_TESTS)
  find_package(GTest REQUIRED)
  file(GLOB_RECURSE PREVIO_TEST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/tests/*_test.cc")
  add_executable(previo_tests ${PREVIO_TEST_SOURCES})
  target_link_libraries(previo_tests PRIVATE previo::core GTest::gtest GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(previo_tests DISCOVERY_TIMEOUT 60)

  # C++ benchmarks (bench/*_bench.cc) build beside the tests; run them by hand or via `previo bench`.
  file(GLOB PREVIO_BENCH_SOURCES CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/bench/*_bench.cc")
  foreach(src ${PREVIO_BENCH_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE previo::core)
  endforeach()
endif()
