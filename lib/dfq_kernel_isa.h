/* dfq_kernel_isa.h: the instruction sets of the fast kernels and their run-time choice, the
 * part of the kernels (dfq_kernel.h, which is private; implemented in dfq_kernel.c) that users
 * of dfq_engine and dfq_encoder see. The best set the CPU supports is used unless the
 * environment variable DFQ_ISA (portable, avx2, avx512) or an explicit choice
 * (dfq_engine_set_isa, dfq_encoder_set_isa) asks for another.
 */
#ifndef DFQ_KERNEL_ISA_H
#define DFQ_KERNEL_ISA_H

typedef enum dfq_kernel_isa {
    DFQ_ISA_AUTO = 0,     /* DFQ_ISA from the environment, else the best supported */
    DFQ_ISA_PORTABLE = 1, /* plain C */
    DFQ_ISA_AVX2 = 2,     /* AVX2 + FMA */
    DFQ_ISA_AVX512 = 3    /* AVX-512F */
} dfq_kernel_isa;

/* 1 if this build and this CPU can run isa (DFQ_ISA_AUTO and DFQ_ISA_PORTABLE: always). */
int dfq_kernel_isa_supported(dfq_kernel_isa isa);
/* The instruction set that DFQ_ISA_AUTO stands for: DFQ_ISA from the environment if it names
 * a supported set, else the best supported one. */
dfq_kernel_isa dfq_kernel_isa_best(void);
/* "portable", "avx2", "avx512" ("auto" for DFQ_ISA_AUTO, "unknown" otherwise). */
const char *dfq_kernel_isa_name(dfq_kernel_isa isa);
/* The set named by text (as dfq_kernel_isa_name), or -1. */
int dfq_kernel_isa_parse(const char *text);

#endif
