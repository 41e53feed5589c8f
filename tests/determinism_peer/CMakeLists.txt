# The second, independent build of the simulator (DESIGN.md section 3, rule 8): the state path
# (sim/), the session reader and writer (record/), the replay verifier and a recorder, nothing else
# (no GL). Configured by tests/determinism_peer/run.sh with another compiler and optimisation level
# (clang++ -O1), and by tests/determinism_peer/cross_arch.sh for aarch64
# (cmake/toolchain-aarch64.cmake); it verifies sessions recorded by the main build and records
# sessions the main build verifies.
find_package(SQLite3 REQUIRED)
find_package(ZLIB REQUIRED)
file(GLOB _rec CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/record/*.cpp)
add_library(peer_record STATIC ${_rec})
target_link_libraries(peer_record PUBLIC staplesim_sim SQLite::SQLite3 PRIVATE ZLIB::ZLIB)
target_include_directories(peer_record PUBLIC ${PROJECT_BINARY_DIR}/generated)
add_dependencies(peer_record staplesim_source_digest)
add_executable(staplesim-peer-verify ${CMAKE_CURRENT_SOURCE_DIR}/verify_main.cpp
               ${PROJECT_SOURCE_DIR}/replay/compatibility.cpp ${PROJECT_SOURCE_DIR}/replay/replayer.cpp
               ${PROJECT_SOURCE_DIR}/replay/session_verify.cpp)
target_link_libraries(staplesim-peer-verify PRIVATE peer_record staplesim_sim)
set_target_properties(staplesim-peer-verify PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
add_executable(staplesim-peer-record ${CMAKE_CURRENT_SOURCE_DIR}/record_main.cpp)
target_link_libraries(staplesim-peer-record PRIVATE peer_record staplesim_sim)
set_target_properties(staplesim-peer-record PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
