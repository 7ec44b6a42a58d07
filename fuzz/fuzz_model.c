/* fuzz_model.c: libFuzzer target for the model file loader (lib/dfq_model.h): the section
 * reader dfq_model_unpack, the network loader from a buffer (dfq_model_load_net_buffer, with
 * and without an expected topology) and from a file (dfq_model_load_net), on the input as
 * it is and resealed (fuzz_common.h).
 *
 * Checks: every call returns 0 or a DFQ_ERR_* code, leaves nothing allocated on failure, and
 * the sections it lists lie inside the buffer; a loaded network saves and loads back to the
 * same parameters, bit for bit, and has the topology it was checked against.
 */

#include "dfq_alloc.h"
#include "dfq_autoencoder.h"
#include "dfq_error.h"
#include "dfq_model.h"
#include "fuzz_common.h"

static int known_code(int rc)
{
    return rc == DFQ_OK || strcmp(dfq_error_name(rc), "DFQ_ERR_UNKNOWN") != 0;
}

static void check_unpack(const uint8_t *b, size_t len)
{
    dfq_model_section s[DFQ_MODEL_MAX_SECTIONS];
    int n = -1;
    int rc = dfq_model_unpack(b, len, s, DFQ_MODEL_MAX_SECTIONS, &n);
    FUZZ_CHECK(known_code(rc) && rc <= 0);
    if (rc) {
        FUZZ_CHECK(n == 0);
        return;
    }
    FUZZ_CHECK(n >= 0 && n <= DFQ_MODEL_MAX_SECTIONS);
    for (int i = 0; i < n; i++)
        FUZZ_CHECK(s[i].data >= b + 24 && s[i].size <= len && s[i].data + s[i].size <= b + len - 4);
}

/* A loaded network round-trips through a buffer bit for bit. */
static void check_round_trip(const dfq_net *net)
{
    uint8_t *buf = NULL;
    size_t len = 0;
    int rc = dfq_model_save_net_buffer(net, &buf, &len);
    if (rc == DFQ_ERR_NOMEM)
        return;
    FUZZ_CHECK(rc == DFQ_OK);
    dfq_net *back = NULL;
    rc = dfq_model_load_net_buffer(buf, len, net, &back);
    dfq_free(buf);
    if (rc == DFQ_ERR_NOMEM)
        return;
    FUZZ_CHECK(rc == DFQ_OK && back && dfq_net_same_topology(net, back));
    FUZZ_CHECK(back->n_params == net->n_params);
    FUZZ_CHECK(memcmp(back->params, net->params, net->n_params * sizeof *net->params) == 0);
    dfq_net_destroy(back);
}

static void check_load(const uint8_t *b, size_t len, const dfq_net *expect)
{
    long live = dfq_alloc_live();
    dfq_net *net = (dfq_net *)1;
    int rc = dfq_model_load_net_buffer(b, len, expect, &net);
    FUZZ_CHECK(known_code(rc) && rc <= 0);
    if (rc) {
        FUZZ_CHECK(net == NULL && dfq_alloc_live() == live);
        return;
    }
    FUZZ_CHECK(net != NULL && net->n_layers >= 1);
    if (expect)
        FUZZ_CHECK(dfq_net_same_topology(expect, net));
    check_round_trip(net);
    dfq_net_destroy(net);
    FUZZ_CHECK(dfq_alloc_live() == live);
}

/* The file loader: the same bytes through a temporary file. */
static void check_file(const uint8_t *b, size_t len)
{
    const char *path = fuzz_write_input("model", "dfqm", b, len);
    if (!path)
        return;
    long live = dfq_alloc_live();
    dfq_net *net = (dfq_net *)1;
    int rc = dfq_model_load_net(path, NULL, &net);
    FUZZ_CHECK(known_code(rc) && rc <= 0);
    FUZZ_CHECK(rc ? net == NULL : net != NULL);
    dfq_net_destroy(net);
    FUZZ_CHECK(dfq_alloc_live() == live);
    /* the buffer loader agrees with the file loader */
    net = NULL;
    int rc2 = dfq_model_load_net_buffer(b, len, NULL, &net);
    dfq_net_destroy(net);
    FUZZ_CHECK(rc == rc2 || rc == DFQ_ERR_NOMEM || rc2 == DFQ_ERR_NOMEM);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static dfq_net *expect;
    if (!expect) { /* the encoder of the seeds (make_seeds.c) */
        dfq_net *ae = NULL;
        if (dfq_autoencoder_create(&ae, "6x6,r3:4x4,2", 1) != DFQ_OK ||
            dfq_autoencoder_encoder(&expect, ae) != DFQ_OK)
            abort();
        dfq_net_destroy(ae);
    }
    check_unpack(data, size);
    check_load(data, size, NULL);
    check_load(data, size, expect);
    check_file(data, size);
    uint8_t *copy = fuzz_copy(data, size);
    if (copy && fuzz_reseal_model(copy, size)) {
        check_unpack(copy, size);
        check_load(copy, size, NULL);
        check_load(copy, size, expect);
    }
    free(copy);
    return 0;
}
