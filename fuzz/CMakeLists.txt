# libFuzzer targets, one per parser of untrusted input (issue 8, item 3).
# Included from the top-level CMakeLists.txt when SKETCHANIM_FUZZ is ON, which
# requires clang and already compiles everything with
# -fsanitize=fuzzer-no-link,address,undefined. Each target is built from the
# few library sources it exercises (not the whole sketchanim_core, whose
# CGAL-heavy files would make a fuzz build take many minutes), so
#   cmake --build build-fuzz --target fuzz_skeleton fuzz_tracks fuzz_image fuzz_gif
# builds in a minute. scripts/fuzz.sh builds and runs them.
set(SKETCHANIM_FUZZ_SRC ${PROJECT_SOURCE_DIR}/src)
set(SKETCHANIM_FUZZ_TARGETS
    "skeleton:skeleton.cpp fs_util.cpp"
    "tracks:tracks.cpp fs_util.cpp"
    "image:image_io.cpp fs_util.cpp"
    "gif:gif.cpp fs_util.cpp")
foreach(entry ${SKETCHANIM_FUZZ_TARGETS})
  string(REPLACE ":" ";" parts "${entry}")
  list(GET parts 0 name)
  list(GET parts 1 sources)
  separate_arguments(sources)
  list(TRANSFORM sources PREPEND ${SKETCHANIM_FUZZ_SRC}/)
  add_executable(fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cpp ${sources})
  target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR}/include ${SKETCHANIM_FUZZ_SRC})
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer -g)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(fuzz_${name} PRIVATE ${OpenCV_LIBS} Eigen3::Eigen nlohmann_json::nlohmann_json
                        Threads::Threads)
  target_compile_definitions(fuzz_${name} PRIVATE SKETCHANIM_VERSION="${PROJECT_VERSION}")
endforeach()
