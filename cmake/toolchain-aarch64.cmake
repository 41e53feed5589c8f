# Cross build for aarch64 with Debian's cross toolchain (crossbuild-essential-arm64) and multiarch
# arm64 libraries (scripts/cross_deps.sh installs both). Used by tests/determinism_peer/cross_arch.sh
# for the peer build:  cmake -DCMAKE_TOOLCHAIN_FILE=cmake/toolchain-aarch64.cmake -DSTAPLESIM_ONLY_SIM=ON
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
# Multiarch: the arm64 libraries live in /usr/lib/aarch64-linux-gnu next to the host's, so no
# sysroot; the library architecture makes find_package pick their CMake configs and .so files.
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
# Run the cross-built test programs (try_run, the verifier) under qemu-user.
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64)
