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

# The studio's API (app/studio_*): request handling after routing, without
# HTTP or child processes (jobs stay queued).
set(SKETCHANIM_FUZZ_APP ${PROJECT_SOURCE_DIR}/app)
add_executable(fuzz_studio ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_studio.cpp
               ${SKETCHANIM_FUZZ_APP}/studio_state.cpp ${SKETCHANIM_FUZZ_APP}/studio_child.cpp
               ${SKETCHANIM_FUZZ_APP}/studio_sniff.cpp ${SKETCHANIM_FUZZ_APP}/studio_zip.cpp
               ${SKETCHANIM_FUZZ_SRC}/skeleton.cpp ${SKETCHANIM_FUZZ_SRC}/fs_util.cpp
               ${SKETCHANIM_FUZZ_SRC}/image_io.cpp ${SKETCHANIM_FUZZ_SRC}/gif.cpp)
target_include_directories(fuzz_studio PRIVATE ${PROJECT_SOURCE_DIR}/include ${SKETCHANIM_FUZZ_APP})
target_compile_options(fuzz_studio PRIVATE -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer -g)
target_link_options(fuzz_studio PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(fuzz_studio PRIVATE ${OpenCV_LIBS} Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads)
target_compile_definitions(fuzz_studio PRIVATE SKETCHANIM_VERSION="${PROJECT_VERSION}")

