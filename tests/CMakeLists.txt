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
    SKETCHANIM_TEST_TMP="${CMAKE_BINARY_DIR}/test_tmp"
    SKETCHANIM_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
  add_dependencies(test_${stage} sketchanim)
  if(stage STREQUAL "studio")  # the studio's API tests talk HTTP with cpp-httplib's client
    target_link_libraries(test_${stage} PRIVATE PkgConfig::HTTPLIB)
  endif()
  gtest_discover_tests(test_${stage} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${stage})
endforeach()

# valgrind memcheck on the whole pipeline in process (see the source's header
# comment for why it links no codec library). Not in sanitizer builds.
add_executable(valgrind_pipeline_e2e ${CMAKE_CURRENT_SOURCE_DIR}/valgrind/pipeline_e2e.cpp)
target_compile_options(valgrind_pipeline_e2e PRIVATE -Wall -Wextra)
# --as-needed drops OpenCV's imgcodecs/videoio, which this program never calls.
target_link_options(valgrind_pipeline_e2e PRIVATE -Wl,--as-needed)
target_link_libraries(valgrind_pipeline_e2e PRIVATE sketchanim_core)
find_program(VALGRIND_PROGRAM valgrind)
if(VALGRIND_PROGRAM AND NOT SKETCHANIM_SANITIZE AND NOT SKETCHANIM_TSAN)
  add_test(NAME Valgrind.PipelineEndToEnd
           COMMAND ${VALGRIND_PROGRAM} --error-exitcode=9 --leak-check=full
                   --show-leak-kinds=definite,indirect --errors-for-leak-kinds=definite,indirect
                   $<TARGET_FILE:valgrind_pipeline_e2e>)
  set_tests_properties(Valgrind.PipelineEndToEnd PROPERTIES LABELS valgrind TIMEOUT 1500)
endif()
