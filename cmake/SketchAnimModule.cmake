# sketchanim_module(NAME [DEPS m...] [PRIVATE_DEPS m...] [TEST_DEPS m...]
#                   [LIBS t...] [PRIVATE_LIBS t...] [PRODUCT])
#
# One library per folder src/sketchanim/NAME/: every NAME/*.cpp but the tests
# becomes the static library sketchanim_NAME; NAME/*_test.cpp are its tests
# (one executable test_<file> each, built by tests/CMakeLists.txt).
#   DEPS          modules whose headers NAME's headers include (linked PUBLIC)
#   PRIVATE_DEPS  modules only NAME's sources include (linked PRIVATE)
#   TEST_DEPS     further modules NAME's tests may use (the evaluation code, I/O)
#   LIBS / PRIVATE_LIBS  third-party targets, PUBLIC / PRIVATE likewise
# The dependency rule is checked at build time (cmake/check_layering.cmake):
# a file including a module its own module does not depend on fails the build.
set(SKETCHANIM_SRC_ROOT ${PROJECT_SOURCE_DIR}/src)
function(sketchanim_module name)
  cmake_parse_arguments(M "" "" "DEPS;PRIVATE_DEPS;TEST_DEPS;LIBS;PRIVATE_LIBS" ${ARGN})
  set(dir ${SKETCHANIM_SRC_ROOT}/sketchanim/${name})
  file(GLOB sources CONFIGURE_DEPENDS ${dir}/*.cpp)
  file(GLOB tests CONFIGURE_DEPENDS ${dir}/*_test.cpp)
  if(tests)
    list(REMOVE_ITEM sources ${tests})
  endif()
  set(target sketchanim_${name})
  add_library(${target} STATIC ${sources})
  add_library(SketchAnim::${name} ALIAS ${target})
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${SKETCHANIM_SRC_ROOT}>)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
  list(TRANSFORM M_DEPS PREPEND sketchanim_ OUTPUT_VARIABLE public_deps)
  list(TRANSFORM M_PRIVATE_DEPS PREPEND sketchanim_ OUTPUT_VARIABLE private_deps)
  target_link_libraries(${target} PUBLIC ${public_deps} ${M_LIBS} PRIVATE ${private_deps} ${M_PRIVATE_LIBS})
  add_dependencies(${target} sketchanim_layering)
  set_property(GLOBAL APPEND PROPERTY SKETCHANIM_MODULES ${name})
  foreach(v DEPS PRIVATE_DEPS TEST_DEPS)
    list(JOIN M_${v} "," ${v}_text)
  endforeach()
  set_property(GLOBAL APPEND PROPERTY SKETCHANIM_LAYERING_RULES
               "${name}|${dir}|${DEPS_text}|${PRIVATE_DEPS_text}|${TEST_DEPS_text}")
  set_property(GLOBAL PROPERTY SKETCHANIM_TESTS_${name} ${tests})
  set_property(GLOBAL PROPERTY SKETCHANIM_TEST_DEPS_${name} ${M_TEST_DEPS})
endfunction()

# The layering check: runs before any module compiles and whenever a source changes.
function(sketchanim_layering_check)
  get_property(rules GLOBAL PROPERTY SKETCHANIM_LAYERING_RULES)
  get_property(extra GLOBAL PROPERTY SKETCHANIM_LAYERING_EXTRA)
  set(rules_file ${CMAKE_BINARY_DIR}/layering_rules.txt)
  string(REPLACE ";" "\n" text "${rules}")
  string(REPLACE ";" "\n" extra_text "${extra}")
  file(GENERATE OUTPUT ${rules_file} CONTENT "${text}\n${extra_text}\n")
  file(GLOB_RECURSE watched CONFIGURE_DEPENDS ${SKETCHANIM_SRC_ROOT}/*.h ${SKETCHANIM_SRC_ROOT}/*.cpp
       ${PROJECT_SOURCE_DIR}/app/*.h ${PROJECT_SOURCE_DIR}/app/*.cpp)
  set(stamp ${CMAKE_BINARY_DIR}/layering.stamp)
  add_custom_command(
    OUTPUT ${stamp}
    COMMAND ${CMAKE_COMMAND} -DRULES=${rules_file} -DSTAMP=${stamp}
            -P ${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake
    DEPENDS ${watched} ${rules_file} ${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake
    COMMENT "Checking the module dependency rule (docs/ARCHITECTURE.md)"
    VERBATIM)
  add_custom_target(sketchanim_layering_run DEPENDS ${stamp})
  add_dependencies(sketchanim_layering sketchanim_layering_run)
endfunction()
