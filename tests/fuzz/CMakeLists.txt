# Sanitizer and fuzzing build (scripts/ci_stages/20-sanitizers.sh, 30-fuzz.sh): configured with
# clang++ and -DSTAPLESIM_FUZZ=ON, the libraries compiled with -fsanitize=address,undefined and
# fuzzer coverage (-fsanitize=fuzzer-no-link). Builds only what the stages need:
#   fuzz_scene fuzz_trajectory fuzz_ndjson fuzz_mesh fuzz_session   libFuzzer targets
#   san_tests   the library-level suites that matter for untrusted input (sim input and mesh
#               readers, the session reader/writer and codec, the hardening unit tests, the fuzz
#               corpus and crasher regressions), linked against sim + record only.
find_package(GTest REQUIRED)
foreach(t scene trajectory ndjson mesh session)
  add_executable(fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE staplesim_record staplesim_sim)
  target_compile_definitions(fuzz_${t} PRIVATE STAPLESIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()
set(_san_src
  ${PROJECT_SOURCE_DIR}/tests/record/checkpoint_codec_test.cpp
  ${PROJECT_SOURCE_DIR}/tests/record/schema_test.cpp
  ${PROJECT_SOURCE_DIR}/tests/record/session_refuse_test.cpp
  ${PROJECT_SOURCE_DIR}/tests/record/session_roundtrip_test.cpp
  ${PROJECT_SOURCE_DIR}/tests/record/writer_thread_test.cpp
  ${PROJECT_SOURCE_DIR}/tests/sim/input_test.cpp
  ${PROJECT_SOURCE_DIR}/tests/sim/trajectory_test.cpp
  ${PROJECT_SOURCE_DIR}/tests/sim/scene_test.cpp
  ${PROJECT_SOURCE_DIR}/tests/sim/mesh_io_test.cpp
  ${PROJECT_SOURCE_DIR}/tests/sim/state_hash_test.cpp)
file(GLOB _hardening_units CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/hardening/*_unit_test.cpp)
add_executable(san_tests ${_san_src} ${_hardening_units})
target_link_libraries(san_tests PRIVATE staplesim_record staplesim_sim GTest::gtest GTest::gtest_main Eigen3::Eigen)
target_compile_definitions(san_tests PRIVATE STAPLESIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           STAPLESIM_BINARY_DIR="${PROJECT_BINARY_DIR}")
