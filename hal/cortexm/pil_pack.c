/* SPDX-License-Identifier: MIT */
#include "pil_format.h"

/* A field added to brake_outputs_t must be added to PIL_OUT_FIELDS too:
 * this size check fails the build until then. */
_Static_assert(sizeof(brake_outputs_t) == 96u, "brake_outputs_t changed: update PIL_OUT_FIELDS");
_Static_assert(sizeof(pil_in_header_t) == 24u + PIL_LABEL_LEN, "header has no padding");
_Static_assert(sizeof(pil_out_header_t) == 16u, "header has no padding: tools/pil.py reads it as 4 words");

void pil_pack_outputs(const brake_outputs_t *out, int32_t words[])
{
    unsigned i = 0u;
#define PIL_PACK_FIELD(f) words[i++] = (int32_t)out->f;
    PIL_OUT_FIELDS(PIL_PACK_FIELD)
#undef PIL_PACK_FIELD
}
