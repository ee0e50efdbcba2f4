# firmware/: the control binary and the libraries it is made of.
#   can/   ODrive CAN Simple protocol (DBC -> cantools C, typed C++ codec)
#   io/    CAN bus backends (SocketCAN, UDP multicast in python-can's format)
#   core/  control core: models, ASMC, trajectories, safety (no OS, no I/O)
#   app/   the fixed-rate loop, telemetry and LCM bridge, main()
add_subdirectory(io)
add_subdirectory(can)
add_subdirectory(core)
add_subdirectory(app)
