# armloop::learned: the NN runtime's networks behind InverseDynamicsNet, over
# the committed model headers (untrained ones are fine: these tests check
# the mechanics, not the fit).
armloop_add_gtest(test_learned_rnn_net
  SOURCES test_rnn_net.cpp test_model_registry.cpp test_golden_vectors.cpp
  LIBS armloop::learned armloop::models armloop_malloc_guard)
