# armloop::learned: the learned inverse dynamics of the two-link arm behind
# the core's InverseDynamicsNet, over the C99 NN runtime (armloop::nn), and
# the registry of the committed model headers (firmware/models/).
include(GNUInstallDirs)

add_library(learned STATIC
  src/aligned_buffer.cpp
  src/model_registry.cpp
  src/rnn_net.cpp)
target_include_directories(learned PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(learned PUBLIC armloop::core armloop::nn PRIVATE armloop::models)
target_compile_features(learned PUBLIC cxx_std_17)
armloop_target_warnings(learned)
armloop_export(learned)
install(DIRECTORY include/armloop DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# Streams feature rows through a committed model (torque quality on held-out
# data without torch: `armloop report table2 --dataset`).
add_executable(armloop_nn_replay tools/nn_replay.cpp)
target_link_libraries(armloop_nn_replay PRIVATE learned)
armloop_target_warnings(armloop_nn_replay)
