/* consumer.c: a program outside the dfq tree that uses the installed libdfq (docs/install.md):
 * loads an autoencoder model file, takes its encoder half and prints the codes of the
 * noise-free images of the 30 evaluation start states of the grid world.
 *
 *   dfq-consumer MODEL.dfq      e.g. the models/autoencoder-gen1.dfq of a dfq-experiment run
 *
 * Output: "libdfq VERSION", then one line per start: "x y code_0 code_1 ..." (%.9g). Exit
 * status 0, 1 on failure (the file and the library's reason on stderr), 2 on bad usage.
 * Built with CMake (CMakeLists.txt: find_package(dfq)) or with pkg-config (Makefile).
 */
#include <stdio.h>
#include <string.h>

#include <dfq_alloc.h>
#include <dfq_autoencoder.h>
#include <dfq_encoder.h>
#include <dfq_error.h>
#include <dfq_model.h>
#include <dfq_version.h>
#include <dfq_world.h>

enum { SIDE = DFQ_WORLD_IMAGE_SIDE, PIXELS = SIDE * SIDE };

/* Prints the codes of the evaluation starts' images through encoder. 0, or a DFQ_ERR_* code. */
static int print_codes(dfq_encoder *encoder)
{
    dfq_state starts[DFQ_WORLD_EVAL_STARTS];
    dfq_world_eval_starts(starts);
    size_t n_code = dfq_encoder_outputs(encoder);
    float image[PIXELS];
    float *code = dfq_calloc(n_code, sizeof *code);
    if (!code)
        return DFQ_ERR_NOMEM;
    int rc = DFQ_OK;
    for (int i = 0; i < DFQ_WORLD_EVAL_STARTS && !rc; i++) {
        rc = dfq_world_render(starts[i], SIDE, SIDE, DFQ_WORLD_PIXELS_PER_METRE, image);
        if (!rc)
            rc = dfq_encoder_encode(encoder, image, code);
        if (rc)
            break;
        printf("%g %g", starts[i].x, starts[i].y);
        for (size_t k = 0; k < n_code; k++)
            printf(" %.9g", code[k]);
        printf("\n");
    }
    dfq_free(code);
    return rc;
}

int main(int argc, char **argv)
{
    if (argc != 2 || !strcmp(argv[1], "--help")) {
        fprintf(argc == 2 ? stdout : stderr, "usage: dfq-consumer MODEL.dfq\n");
        return argc == 2 ? 0 : 2;
    }
    if (strcmp(dfq_version(), DFQ_VERSION) != 0) {
        fprintf(stderr, "dfq-consumer: compiled with libdfq %s headers, linked with %s\n",
                DFQ_VERSION, dfq_version());
        return 1;
    }
    dfq_net *autoencoder = NULL, *encoder_net = NULL;
    dfq_encoder *encoder = NULL;
    int rc = dfq_model_load_net(argv[1], NULL, &autoencoder);
    if (!rc)
        rc = dfq_autoencoder_encoder(&encoder_net, autoencoder);
    if (!rc)
        rc = dfq_encoder_create(&encoder, encoder_net, 1);
    if (!rc && dfq_encoder_inputs(encoder) != PIXELS)
        rc = DFQ_ERR_TOPOLOGY;
    if (!rc) {
        printf("libdfq %s\n", dfq_version());
        rc = print_codes(encoder);
    }
    if (rc)
        fprintf(stderr, "dfq-consumer: %s: %s\n", argv[1], dfq_strerror(rc));
    dfq_encoder_destroy(encoder);
    dfq_net_destroy(encoder_net);
    dfq_net_destroy(autoencoder);
    return rc ? 1 : 0;
}
