# Cross build for aarch64 (arm64) Linux with Debian's cross compiler and multiarch libraries:
#   scripts/install-deps-aarch64.sh   (crossbuild-essential-arm64, qemu-user-static, the :arm64 -dev packages)
#   cmake -S . -B build/aarch64 -G Ninja -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/aarch64-linux-gnu.cmake \
#         -DHOLOSCENE_WITH_PCL=OFF -DHOLOSCENE_BUILD_TESTS=ON
# The arm64 runtime libraries live in the host's multiarch tree (/usr/lib/aarch64-linux-gnu), the -dev
# packages that do not co-install in HOLOSCENE_AARCH64_PREFIX (scripts/install-deps-aarch64.sh says why),
# searched first. CMAKE_LIBRARY_ARCHITECTURE makes find_package and find_library look in the aarch64
# folders, never the x86_64 ones. Tests and try_run go through qemu (CMAKE_CROSSCOMPILING_EMULATOR).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)

set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)

# Host programs (none needed by the build) from the host; libraries, headers and CMake packages of the
# target only. The packages' configs in /usr/lib/aarch64-linux-gnu/cmake and arch-independent ones
# (Eigen3 in /usr/share) are both under "/".
if(NOT HOLOSCENE_AARCH64_PREFIX)
  set(HOLOSCENE_AARCH64_PREFIX "$ENV{HOLOSCENE_AARCH64_PREFIX}")
endif()
if(NOT HOLOSCENE_AARCH64_PREFIX)
  set(HOLOSCENE_AARCH64_PREFIX /opt/holoscene-aarch64)
endif()
set(HOLOSCENE_AARCH64_PREFIX ${HOLOSCENE_AARCH64_PREFIX} CACHE PATH "Unpacked arm64 -dev packages")
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES HOLOSCENE_AARCH64_PREFIX)
set(CMAKE_FIND_ROOT_PATH ${HOLOSCENE_AARCH64_PREFIX} /usr/aarch64-linux-gnu /)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)

# pkg-config (used by some find modules) must read the arm64 .pc files only.
set(ENV{PKG_CONFIG_LIBDIR}
  ${HOLOSCENE_AARCH64_PREFIX}/usr/lib/aarch64-linux-gnu/pkgconfig:/usr/lib/aarch64-linux-gnu/pkgconfig:/usr/share/pkgconfig)

find_program(HOLOSCENE_QEMU_AARCH64 NAMES qemu-aarch64-static qemu-aarch64)
if(HOLOSCENE_QEMU_AARCH64)
  # The arm64 loader and libc come from libc6:arm64 (multiarch); the unpacked libraries are found through
  # the build tree's RPATH, and through LD_LIBRARY_PATH for executables installed without it.
  set(CMAKE_CROSSCOMPILING_EMULATOR ${HOLOSCENE_QEMU_AARCH64}
    -E LD_LIBRARY_PATH=${HOLOSCENE_AARCH64_PREFIX}/usr/lib/aarch64-linux-gnu)
endif()
