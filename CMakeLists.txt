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

# The library: every stage in src/ (one header per stage in include/sketchanim/).
file(GLOB SKETCHANIM_CORE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*.cpp)
add_library(sketchanim_core STATIC ${SKETCHANIM_CORE_SOURCES})
target_include_directories(sketchanim_core PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_compile_options(sketchanim_core PRIVATE -Wall -Wextra)
target_link_libraries(sketchanim_core PUBLIC ${OpenCV_LIBS} Eigen3::Eigen CGAL::CGAL
                      nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(sketchanim_core PUBLIC SKETCHANIM_VERSION="${PROJECT_VERSION}")

# The executable: app/main.cpp plus one app/cmd_*.cpp per subcommand.
file(GLOB SKETCHANIM_APP_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/app/*.cpp)
# The studio's page (web/*), embedded in the binary as generated C++.
file(GLOB_RECURSE SKETCHANIM_WEB_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/web/*)
list(FILTER SKETCHANIM_WEB_FILES EXCLUDE REGEX "(~|\\.swp|\\.tmp)$")
list(SORT SKETCHANIM_WEB_FILES)
set(SKETCHANIM_WEB_CPP ${CMAKE_BINARY_DIR}/generated/web_assets.cpp)
string(REPLACE ";" "|" SKETCHANIM_WEB_FILE_ARG "${SKETCHANIM_WEB_FILES}")
add_custom_command(
  OUTPUT ${SKETCHANIM_WEB_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${SKETCHANIM_WEB_CPP} "-DFILES=${SKETCHANIM_WEB_FILE_ARG}"
          -DROOT=${PROJECT_SOURCE_DIR}/web -P ${PROJECT_SOURCE_DIR}/cmake/embed_web.cmake
  DEPENDS ${SKETCHANIM_WEB_FILES} ${PROJECT_SOURCE_DIR}/cmake/embed_web.cmake
  COMMENT "Embedding the studio page (web/)"
  VERBATIM)
add_executable(sketchanim ${SKETCHANIM_APP_SOURCES} ${SKETCHANIM_WEB_CPP})
target_include_directories(sketchanim PRIVATE ${PROJECT_SOURCE_DIR}/app)
target_compile_options(sketchanim PRIVATE -Wall -Wextra)
target_link_libraries(sketchanim PRIVATE sketchanim_core CLI11::CLI11)
if(HTTPLIB_FOUND)
  target_link_libraries(sketchanim PRIVATE PkgConfig::HTTPLIB)
  target_compile_definitions(sketchanim PRIVATE SKETCHANIM_HAVE_HTTPLIB=1)
endif()
set_target_properties(sketchanim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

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
