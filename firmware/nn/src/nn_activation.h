/* The activation tables (activation_tables.c, generated). Internal. */
#ifndef ARMLOOP_NN_ACTIVATION_H
#define ARMLOOP_NN_ACTIVATION_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define ARMLOOP_NN_TABLE_SIZE 513
extern const int16_t armloop_nn_sigmoid_table[ARMLOOP_NN_TABLE_SIZE];
extern const int16_t armloop_nn_tanh_table[ARMLOOP_NN_TABLE_SIZE];

#ifdef __cplusplus
}
#endif

#endif /* ARMLOOP_NN_ACTIVATION_H */
