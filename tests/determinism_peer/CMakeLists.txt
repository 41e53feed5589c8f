# The second, independent build of the simulator (DESIGN.md section 3, rule 8): the state path
# (sim/), the session reader (record/) and the replay verifier, nothing else. Configured by
# tests/determinism_peer/run.sh with another compiler and optimisation level (clang++ -O1), it
# verifies a session recorded by the main build.
find_package(SQLite3 REQUIRED)
find_package(ZLIB REQUIRED)
file(GLOB _rec CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/record/*.cpp)
add_library(peer_record STATIC ${_rec})
target_link_libraries(peer_record PUBLIC staplesim_sim SQLite::SQLite3 PRIVATE ZLIB::ZLIB)
target_include_directories(peer_record PUBLIC ${PROJECT_BINARY_DIR}/generated)
add_dependencies(peer_record staplesim_source_digest)
add_executable(staplesim-peer-verify ${CMAKE_CURRENT_SOURCE_DIR}/verify_main.cpp
               ${PROJECT_SOURCE_DIR}/replay/session_replay.cpp)
target_link_libraries(staplesim-peer-verify PRIVATE peer_record staplesim_sim)
set_target_properties(staplesim-peer-verify PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
