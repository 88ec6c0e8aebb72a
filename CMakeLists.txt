cmake_minimum_required(VERSION 3.20)
project(sketchanim VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

string(COMPARE EQUAL "${CMAKE_SOURCE_DIR}" "${PROJECT_SOURCE_DIR}" SKETCHANIM_TOP)
option(SKETCHANIM_TESTS "Build the tests" ${SKETCHANIM_TOP})
option(SKETCHANIM_BENCH "Build the benchmarks" ${SKETCHANIM_TOP})
option(SKETCHANIM_SANITIZE "Build with -fsanitize=address,undefined" OFF)
option(SKETCHANIM_FUZZ "libFuzzer targets in fuzz/ (needs clang)" OFF)
option(SKETCHANIM_TSAN "Build with -fsanitize=thread (the tracker's and BBW's parallel parts)" OFF)

# GCC 12 reports a false -Wrestrict for "literal" + std::string (GCC bug 105651).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-Wno-restrict)
endif()

if(SKETCHANIM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

if(SKETCHANIM_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

if(SKETCHANIM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SKETCHANIM_FUZZ needs clang: CC=clang CXX=clang++ cmake ...")
  endif()
  # Everything is instrumented for coverage feedback; the fuzz targets add the driver.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio video)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CGAL REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(Threads REQUIRED)

# The library: one module per folder of src/sketchanim/ (docs/ARCHITECTURE.md),
# then the studio library and the command-line program in app/.
include(${PROJECT_SOURCE_DIR}/cmake/SketchAnimModule.cmake)
add_custom_target(sketchanim_layering)
add_subdirectory(src/sketchanim)
add_subdirectory(app)
sketchanim_layering_check()

if(SKETCHANIM_FUZZ)
  add_subdirectory(fuzz)
endif()
if(SKETCHANIM_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SKETCHANIM_BENCH)
  add_subdirectory(bench)
endif()
