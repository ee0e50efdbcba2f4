/* Which code path this build uses (chosen at compile time, nn_kernels.h),
 * and the list of every path compiled in (for the tests). */
#include "nn_kernels.h"

const armloop_nn_kernels* const armloop_nn_kernel_variants[] = {
    &armloop_nn_kernels_portable,
#ifdef ARMLOOP_NN_HAVE_AVX2
    &armloop_nn_kernels_avx2,
#endif
#ifdef ARMLOOP_NN_HAVE_AVX512VNNI
    &armloop_nn_kernels_avx512vnni,
#endif
    NULL,
};

const char* armloop_nn_kernel_path(void) { return ARMLOOP_NN_DEFAULT_KERNELS->name; }
