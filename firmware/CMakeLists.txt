# firmware/: the control binary and the libraries it is made of.
#   can/   ODrive CAN Simple protocol (DBC -> cantools C, typed C++ codec)
#   io/    CAN bus backends (SocketCAN, UDP multicast in python-can's format)
#   core/  control core: models, ASMC, trajectories, safety (no OS, no I/O)
#   app/   the fixed-rate loop, telemetry and LCM bridge, main()
#   util/  set-up helpers shared by the binaries (flag parsing)
#   nn/    C99 runtime of the learned inverse dynamics (LSTM/GRU, f32 and int8)
#   learned/ the runtime's networks behind the core's InverseDynamicsNet, model registry
#   ik/    position kinematics and the damped least-squares IK (seeded by nn)
#   cartesian/ Cartesian references for the two-link arm, solved by the IK in the tick
add_subdirectory(util)
add_subdirectory(io)
add_subdirectory(can)
add_subdirectory(core)
add_subdirectory(nn)
add_subdirectory(learned)
add_subdirectory(ik)
add_subdirectory(cartesian)
add_subdirectory(app)
