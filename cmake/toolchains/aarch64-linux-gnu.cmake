# Cross toolchain: 64-bit Arm Linux boards (Raspberry Pi 4/5, Jetson, i.MX8),
# with Debian's cross compilers (g++-aarch64-linux-gnu) and the target's
# libraries from Debian multiarch (dpkg --add-architecture arm64;
# liblcm-dev:arm64, which lands in /usr/lib/aarch64-linux-gnu).
#
# Host tools (lcm-gen, cantools) still come from the project venv: they
# generate sources, they never run on the board. Binaries built here run on
# this machine under qemu-user (CMAKE_CROSSCOMPILING_EMULATOR below).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(ARMLOOP_TARGET_TRIPLE aarch64-linux-gnu)

set(CMAKE_C_COMPILER ${ARMLOOP_TARGET_TRIPLE}-gcc)
set(CMAKE_CXX_COMPILER ${ARMLOOP_TARGET_TRIPLE}-g++)
# Multiarch: the target's libraries live beside the host's under /, in
# lib/<triple>; CMAKE_LIBRARY_ARCHITECTURE makes find_library look there first.
set(CMAKE_LIBRARY_ARCHITECTURE ${ARMLOOP_TARGET_TRIPLE})
set(CMAKE_FIND_ROOT_PATH /usr/${ARMLOOP_TARGET_TRIPLE})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)   # generators run on the host
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)    # Eigen's config is arch-independent
set(ENV{PKG_CONFIG_LIBDIR} "/usr/lib/${ARMLOOP_TARGET_TRIPLE}/pkgconfig:/usr/share/pkgconfig")

# Runs target binaries (ctest, try_run) here. No -L: the loader, libc and
# libstdc++ come from the multiarch arm64 packages in /lib/aarch64-linux-gnu
# (what liblcm1:arm64 was built against). `-L /usr/aarch64-linux-gnu` would
# take ld.so from the cross tree but still find libc through the host's
# ld.so.cache in the multiarch tree, and that mix hangs in pthread_create.
find_program(ARMLOOP_QEMU qemu-aarch64)
if(ARMLOOP_QEMU)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${ARMLOOP_QEMU})
endif()
