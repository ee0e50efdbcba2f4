/* Minimal start-up for the footprint images: static constructors, set-up,
 * then the tick forever (a board calls it from its timer interrupt). No
 * C runtime start files (-nostartfiles): no exit(), no atexit table. */
#include <stdint.h>

extern void __libc_init_array(void);
int armloop_mcu_setup(void);
void armloop_mcu_tick(void);
#ifdef ARMLOOP_MCU_IK_SEED
int armloop_mcu_ik_setup(void);
void armloop_mcu_ik_serve(void);
#endif

/* __libc_init_array calls _init (crti.o's, left out with the start files). */
void _init(void);
void _init(void) {}

void _start(void) __attribute__((noreturn));
void _start(void) {
  __libc_init_array();
  if (armloop_mcu_setup() != 0) {
    for (;;) {
    }
  }
#ifdef ARMLOOP_MCU_IK_SEED
  if (armloop_mcu_ik_setup() != 0) {
    for (;;) {
    }
  }
  for (;;) {
    armloop_mcu_tick();
    armloop_mcu_ik_serve();  /* the main loop's work between ticks */
  }
#else
  for (;;) armloop_mcu_tick();
#endif
}
