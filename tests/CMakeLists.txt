find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per tests/<stage>_test.cpp, named test_<stage>, so that
# a stage can be built and run on its own:  cmake --build build --target test_skeleton
file(GLOB SKETCHANIM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src ${SKETCHANIM_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "_test$" "" stage ${name})
  add_executable(test_${stage} ${src} ${CMAKE_CURRENT_SOURCE_DIR}/test_util.cpp)
  target_compile_options(test_${stage} PRIVATE -Wall -Wextra)
  target_link_libraries(test_${stage} PRIVATE sketchanim_core GTest::gtest GTest::gtest_main)
  target_compile_definitions(test_${stage} PRIVATE
    SKETCHANIM_BIN="$<TARGET_FILE:sketchanim>"
    SKETCHANIM_TEST_TMP="${CMAKE_BINARY_DIR}/test_tmp")
  add_dependencies(test_${stage} sketchanim)
  if(stage STREQUAL "studio")  # the studio's API tests talk HTTP with cpp-httplib's client
    target_link_libraries(test_${stage} PRIVATE PkgConfig::HTTPLIB)
  endif()
  gtest_discover_tests(test_${stage} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${stage})
endforeach()
