cmake_minimum_required(VERSION 3.20)
project(staplesim VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# -O2 everywhere (never -O3/-Ofast): the state path must not depend on optimisation tricks.
set(CMAKE_CXX_FLAGS_RELEASE "-O2")

option(STAPLESIM_ONLY_SIM "build only the sim library and the replay verifier (second determinism build)" OFF)
option(STAPLESIM_BUILD_TESTS "build the GoogleTest suites" ON)
option(STAPLESIM_FUZZ "libFuzzer targets and the sanitizer test subset (tests/fuzz; clang, scripts/ci_stages/20-*, 30-*)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# Determinism rules (DESIGN.md section 3): no contraction into FMA, no fast-math, baseline ISA,
# Eigen without SIMD or threads so reductions have one fixed order.
add_library(staplesim_flags INTERFACE)
target_compile_options(staplesim_flags INTERFACE
  -ffp-contract=off -fno-fast-math -fno-associative-math -Wall -Wextra -Wpedantic -Wshadow
  -Wno-missing-field-initializers)
target_compile_definitions(staplesim_flags INTERFACE EIGEN_DONT_VECTORIZE EIGEN_DONT_PARALLELIZE
  EIGEN_MPL2_ONLY STAPLESIM_VERSION="${PROJECT_VERSION}")
target_include_directories(staplesim_flags INTERFACE ${PROJECT_SOURCE_DIR})

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(assimp REQUIRED)

# Build fingerprint: what a session records so that replay can tell whether this build reproduces it.
string(TOUPPER "${CMAKE_BUILD_TYPE}" _bt)
set(STAPLESIM_FLAGS_STRING "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_bt}} -ffp-contract=off -fno-fast-math")
configure_file(sim/build_info.hpp.in ${PROJECT_BINARY_DIR}/generated/sim/build_info_gen.hpp @ONLY)
# record::session_schema_sql() is schemas/session.sql itself: record/session_schema.cpp includes this
# generated literal (an edit of the .sql file re-runs the configure step). Also for the peer build.
file(READ ${PROJECT_SOURCE_DIR}/schemas/session.sql STAPLESIM_SESSION_SQL)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/schemas/session.sql)
configure_file(record/session_schema.inc.in ${PROJECT_BINARY_DIR}/generated/record/session_schema.inc @ONLY)
# Digest of the state-path sources, regenerated at build time whenever one of them changes (the
# build fingerprint carries it; record/fingerprint.cpp includes the header).
file(GLOB _state_path_src CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/sim/*.cpp ${PROJECT_SOURCE_DIR}/sim/*.hpp)
set(STAPLESIM_SOURCE_DIGEST_HEADER ${PROJECT_BINARY_DIR}/generated/sim/source_digest_gen.hpp)
add_custom_command(OUTPUT ${STAPLESIM_SOURCE_DIGEST_HEADER}
  COMMAND ${CMAKE_COMMAND} -DSRC_DIR=${PROJECT_SOURCE_DIR} -DOUT=${STAPLESIM_SOURCE_DIGEST_HEADER}
          -P ${PROJECT_SOURCE_DIR}/scripts/source_digest.cmake
  DEPENDS ${_state_path_src} ${PROJECT_SOURCE_DIR}/scripts/source_digest.cmake
  COMMENT "Digest of the state-path sources (sim/)" VERBATIM)
add_custom_target(staplesim_source_digest DEPENDS ${STAPLESIM_SOURCE_DIGEST_HEADER})

# One static library per folder, sources globbed so a new file needs no CMake edit. A folder whose
# issue has not landed yet has no sources: it is an interface library until then.
function(staplesim_library name folder)
  cmake_parse_arguments(A "" "" "PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  file(GLOB _src CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${folder}/*.cpp)
  if(_src)
    add_library(${name} STATIC ${_src})
    target_link_libraries(${name} PUBLIC staplesim_flags ${A_PUBLIC_DEPS} PRIVATE ${A_PRIVATE_DEPS})
    target_include_directories(${name} PUBLIC ${PROJECT_BINARY_DIR}/generated)
  else()
    add_library(${name} INTERFACE)
    target_link_libraries(${name} INTERFACE staplesim_flags ${A_PUBLIC_DEPS})
  endif()
endfunction()

staplesim_library(staplesim_sim sim PUBLIC_DEPS nlohmann_json::nlohmann_json
                  PRIVATE_DEPS Eigen3::Eigen assimp::assimp)

if(NOT STAPLESIM_ONLY_SIM)
  find_package(SQLite3 REQUIRED)
  find_package(PNG REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
  pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)
  pkg_check_modules(GL REQUIRED IMPORTED_TARGET gl)
  find_package(CLI11 CONFIG QUIET)

  find_package(ZLIB REQUIRED)
  staplesim_library(staplesim_record record PUBLIC_DEPS staplesim_sim SQLite::SQLite3 PRIVATE_DEPS ZLIB::ZLIB)
  add_dependencies(staplesim_record staplesim_source_digest)
  staplesim_library(staplesim_replay replay PUBLIC_DEPS staplesim_record
                    PRIVATE_DEPS PkgConfig::OSMESA PkgConfig::EGL PNG::PNG)
  staplesim_library(staplesim_scoring scoring PUBLIC_DEPS staplesim_replay)

  # Commands and benchmark suites register themselves from static objects, so their sources are
  # compiled straight into the executable (a static library would drop them).
  file(GLOB _cli CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cli/*.cpp ${PROJECT_SOURCE_DIR}/bench/*.cpp)
  add_executable(staplesim ${_cli})
  # Where the shipped scenes and trajectories are (overridable at run time with STAPLESIM_DATA).
  target_compile_definitions(staplesim PRIVATE STAPLESIM_DATA_DIR="${PROJECT_SOURCE_DIR}/sessions")
  target_link_libraries(staplesim PRIVATE staplesim_scoring staplesim_replay staplesim_record
                        staplesim_sim Eigen3::Eigen)
  if(CLI11_FOUND)
    target_link_libraries(staplesim PRIVATE CLI11::CLI11)
  endif()
  # Bullet, only for `bench peer`: Debian's double-precision build (-float64 libraries) when it is
  # there, so the comparison with staplesim (double) does not differ in precision; the precision
  # define and the system-header flag go to the two files that include Bullet only.
  find_package(Bullet QUIET)
  if(BULLET_FOUND)
    set(_bt64 "")
    foreach(_l BulletSoftBody BulletDynamics BulletCollision LinearMath)
      find_library(_bt64_${_l} ${_l}-float64)
      if(_bt64_${_l})
        list(APPEND _bt64 ${_bt64_${_l}})
      endif()
    endforeach()
    target_include_directories(staplesim PRIVATE ${BULLET_INCLUDE_DIRS})
    target_compile_definitions(staplesim PRIVATE STAPLESIM_HAVE_BULLET=1)
    set(_bt_defs "")
    list(LENGTH _bt64 _bt64_n)
    if(_bt64_n EQUAL 4)
      target_link_libraries(staplesim PRIVATE ${_bt64})
      list(APPEND _bt_defs BT_USE_DOUBLE_PRECISION)
    else()
      target_link_libraries(staplesim PRIVATE ${BULLET_LIBRARIES})
    endif()
    set(_bt_inc "")
    foreach(_d ${BULLET_INCLUDE_DIRS})
      list(APPEND _bt_inc -isystem ${_d})  # system headers: their warnings are not ours
    endforeach()
    set_source_files_properties(${PROJECT_SOURCE_DIR}/bench/bench_peer.cpp ${PROJECT_SOURCE_DIR}/bench/peer_deformable.cpp
      PROPERTIES COMPILE_DEFINITIONS "${_bt_defs}" COMPILE_OPTIONS "${_bt_inc}")
  endif()
  set_target_properties(staplesim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
  if(STAPLESIM_FUZZ)
    add_subdirectory(tests/fuzz)
  endif()
else()
  # Second, independent build of the simulator for the cross-build determinism test: only what
  # verifying a session's hash sequence needs.
  add_subdirectory(tests/determinism_peer)
endif()

if(STAPLESIM_BUILD_TESTS AND NOT STAPLESIM_ONLY_SIM)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  # The shipped expert session, recorded once per build for every suite and determinism test that
  # replays the whole of it (tests/tools/expert_session.sh): ctest runs it first as a fixture; the
  # suites that use it wait for it (the others run meanwhile).
  add_test(NAME sessions.expert
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/tools/expert_session.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(sessions.expert PROPERTIES FIXTURES_SETUP "expert_session;scoring_sessions"
                       TIMEOUT 900 COST 5000)
  # The scoring suite's three perturbed sessions (tests/scoring/expert_test.cpp ScoringSessions.*),
  # one fixture test each, so they are recorded side by side with other tests.
  foreach(_s Shallow FiredAtLock Rotated)
    add_test(NAME sessions.scoring_${_s} COMMAND test_scoring --gtest_filter=ScoringSessions.${_s}
             WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
    set_tests_properties(sessions.scoring_${_s} PROPERTIES FIXTURES_SETUP scoring_sessions TIMEOUT 900 COST 3000)
  endforeach()
  foreach(suite sim record replay scoring study hardening cli)
    file(GLOB _t CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/${suite}/*.cpp)
    if(_t)
      add_executable(test_${suite} ${_t})
      target_link_libraries(test_${suite} PRIVATE staplesim_scoring staplesim_replay staplesim_record
                            staplesim_sim GTest::gtest GTest::gtest_main Eigen3::Eigen)
      target_compile_definitions(test_${suite} PRIVATE
        STAPLESIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" STAPLESIM_BINARY_DIR="${PROJECT_BINARY_DIR}")
      if(suite STREQUAL "cli" OR suite STREQUAL "replay" OR suite STREQUAL "scoring"
         OR suite STREQUAL "study" OR suite STREQUAL "hardening")
        add_dependencies(test_${suite} staplesim)  # they run the executable
      endif()
      set(_props TIMEOUT 600)
      if(suite STREQUAL "replay")
        list(APPEND _props FIXTURES_REQUIRED expert_session)  # clitest::expert_session()
      elseif(suite STREQUAL "scoring")
        list(APPEND _props FIXTURES_REQUIRED scoring_sessions)  # sessions.expert is one of its setups
      endif()
      gtest_discover_tests(test_${suite} WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
                           DISCOVERY_TIMEOUT 60 PROPERTIES ${_props})
    endif()
  endforeach()
  # Replay by a second build (clang++ -O1) of a session recorded by this one.
  add_test(NAME determinism.cross_build
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/determinism_peer/run.sh ${PROJECT_BINARY_DIR})
  # COST: the longest tests start first (ctest -j: descending cost), else they are the last ones
  # and the run ends with them alone on the machine. Neither requires the fixture: their first part
  # (packages, peer build) does not need the session, expert_session.sh waits for it if need be.
  set_tests_properties(determinism.cross_build PROPERTIES TIMEOUT 1500 COST 4000)
  # Replay across architectures, x86-64 <-> aarch64 under qemu-user (cmake/toolchain-aarch64.cmake);
  # skipped (77) only where scripts/cross_deps.sh cannot install the cross packages.
  add_test(NAME determinism.cross_arch
           COMMAND bash ${PROJECT_SOURCE_DIR}/tests/determinism_peer/cross_arch.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(determinism.cross_arch PROPERTIES TIMEOUT 1500 SKIP_RETURN_CODE 77 COST 10000)
endif()
