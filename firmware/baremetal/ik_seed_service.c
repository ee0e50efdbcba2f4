/* The IK seed network (firmware/nn/src/ik_seed.c) as a board would hold it
 * beside the tick: the committed model named by ARMLOOP_MCU_IK_SEED
 * (firmware/models/<name>.h) with static scratch, answering one target at a
 * time from the main loop, between ticks (the seed takes far longer than a
 * tick may). Only the seed: the Eigen IK solver that refines it is the
 * Linux binary's (firmware/ik). Nothing here allocates. */
#include <stddef.h>

#include ARMLOOP_MCU_IK_SEED_HEADER
#include "armloop_nn/armloop_nn.h"

#define MCU_CAT_(a, b) a##b
#define MCU_CAT(a, b) MCU_CAT_(a, b)
#define IK_MODEL MCU_CAT(ARMLOOP_MCU_IK_SEED, _model)
#define IK_JOINTS MCU_CAT(ARMLOOP_MCU_IK_SEED_UPPER, _N_JOINTS)

/* The tsai7 seeds (7 joints, 64 wide) need 576 bytes (f32) and 512 (s8);
 * set-up refuses a model that needs more. */
#define IK_SCRATCH_BYTES 1024
static unsigned char ik_scratch[IK_SCRATCH_BYTES] __attribute__((aligned(ARMLOOP_NN_ALIGNMENT)));

/* What the board's request handler fills in and reads back (volatile: the
 * compiler must keep the whole network). */
volatile int armloop_mcu_ik_pending;
volatile float armloop_mcu_ik_target[3];       /* m */
volatile float armloop_mcu_ik_seed[IK_JOINTS]; /* rad */
volatile int armloop_mcu_ik_status;           /* armloop_nn_status of the last answer */

int armloop_mcu_ik_setup(void);
void armloop_mcu_ik_serve(void);

#if ARMLOOP_MCU_IK_SEED_S8
#define IK_FN(suffix) armloop_nn_ik_seed_s8_##suffix
#else
#define IK_FN(suffix) armloop_nn_ik_seed_f32_##suffix
#endif

int armloop_mcu_ik_setup(void) {
  return IK_FN(validate)(&IK_MODEL) == ARMLOOP_NN_OK && IK_FN(buffer_size)(&IK_MODEL) <= IK_SCRATCH_BYTES ? 0 : 1;
}

void armloop_mcu_ik_serve(void) {
  float target[3], q[IK_JOINTS];
  int i;
  if (!armloop_mcu_ik_pending) return;
  for (i = 0; i < 3; ++i) target[i] = armloop_mcu_ik_target[i];
  armloop_mcu_ik_status = (int)IK_FN(run)(&IK_MODEL, ik_scratch, target, q);
  for (i = 0; i < IK_JOINTS; ++i) armloop_mcu_ik_seed[i] = q[i];
  armloop_mcu_ik_pending = 0;
}
