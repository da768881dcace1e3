cmake_minimum_required(VERSION 3.22)
# C is needed: PCL's VTK config looks for MPI::MPI_C.
project(telepresence VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# No -march=native: Debian's Eigen/PCL are built without it (alignment mismatch).
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(TP_BUILD_TESTS "Build unit tests" ON)
option(TP_BUILD_BENCHMARKS "Build benchmark programs" ON)
# Sanitizer builds (issue 17 part 2; `make test-asan`, `make test-tsan`): e.g. address,undefined or
# thread. Every target of the build gets the flags; empty (the default) changes nothing.
set(TP_SANITIZE "" CACHE STRING "Sanitizers for -fsanitize= (address,undefined or thread); empty: none")
if(TP_SANITIZE)
  add_compile_options(-fsanitize=${TP_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all -g)
  add_link_options(-fsanitize=${TP_SANITIZE})
endif()
# libFuzzer harnesses (issue 17 part 1; `make fuzz`): needs clang (CMAKE_CXX_COMPILER=clang++-14).
# Libraries are instrumented for coverage with ASan+UBSan; build only the fuzz targets in that dir.
option(TP_FUZZ "Build the libFuzzer harnesses in fuzz/ (clang only)" OFF)
if(TP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TP_FUZZ=ON needs clang (e.g. -DCMAKE_CXX_COMPILER=clang++-14), got ${CMAKE_CXX_COMPILER_ID}")
  endif()
  # -O1 -gline-tables-only (build type Fuzz, as OSS-Fuzz builds): quick to compile, asserts kept.
  set(CMAKE_C_FLAGS_FUZZ "-O1 -gline-tables-only")
  set(CMAKE_CXX_FLAGS_FUZZ "-O1 -gline-tables-only")
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio)
find_package(embree 3 REQUIRED)
find_package(Ceres 2.1 REQUIRED)
find_package(Threads REQUIRED)
if(TP_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  enable_testing()
endif()
if(TP_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# Where tests look for third-party data when TP_DATASETS is unset.
set(TP_DEFAULT_DATASETS_DIR "${CMAKE_SOURCE_DIR}/../shared/datasets")

include(cmake/TpHelpers.cmake)
include_directories(${CMAKE_SOURCE_DIR})

add_subdirectory(core)
add_subdirectory(calib)
add_subdirectory(datasets)
add_subdirectory(acquisition)
add_subdirectory(transport)
add_subdirectory(haptic_ctrl)
add_subdirectory(sim)
add_subdirectory(local_station)
add_subdirectory(anatomy)
add_subdirectory(apps)
add_subdirectory(tests)
add_subdirectory(fuzz)
