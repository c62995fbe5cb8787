/* SPDX-License-Identifier: MIT */
#define _POSIX_C_SOURCE 200809L
#include "vehicle_load.h"

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "brake_ctrl.h"
#include "calib_check.h"
#include "calib_fields.h"
#include "plant.h"
#include "vehicles.h"

_Static_assert(VEHICLE_LOAD_LINE_MAX > 512, "image lines hold 16 doubles");
_Static_assert(sizeof(int) == sizeof(int32_t), "plant int fields are parsed as int32");

static bool ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s);
    size_t m = strlen(suffix);
    return n >= m && strcmp(s + n - m, suffix) == 0;
}

static char *trim(char *s)
{
    while (*s == ' ' || *s == '\t') {
        s++;
    }
    size_t n = strlen(s);
    while (n > 0 && (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\n' || s[n - 1] == '\r')) {
        s[--n] = '\0';
    }
    return s;
}

static size_t elem_size(unsigned type)
{
    switch (type) {
    case CALIB_FIELD_U8:
    case CALIB_FIELD_CHAR:
        return 1u;
    case CALIB_FIELD_U16:
        return sizeof(uint16_t);
    case CALIB_FIELD_U32:
        return sizeof(uint32_t);
    case CALIB_FIELD_I32:
        return sizeof(int32_t);
    case CALIB_FIELD_DOUBLE:
        return sizeof(double);
    case CALIB_FIELD_INT:
        return sizeof(int);
    default:
        return 0u;
    }
}

/* One number token into dst as the field's C type; false with a reason. */
static bool store_number(unsigned type, const char *tok, unsigned char *dst, const char **why)
{
    char *end = NULL;
    errno = 0;
    if (type == CALIB_FIELD_DOUBLE) {
        double x = strtod(tok, &end);
        if (end == tok || *end != '\0' || errno == ERANGE || !isfinite(x)) {
            *why = "not a finite number";
            return false;
        }
        memcpy(dst, &x, sizeof x);
        return true;
    }
    long long x = strtoll(tok, &end, 0);
    if (end == tok || *end != '\0') {
        *why = "not an integer";
        return false;
    }
    long long lo = 0;
    long long hi = 0;
    switch (type) {
    case CALIB_FIELD_U8:
        hi = UINT8_MAX;
        break;
    case CALIB_FIELD_U16:
        hi = UINT16_MAX;
        break;
    case CALIB_FIELD_U32:
        hi = UINT32_MAX;
        break;
    case CALIB_FIELD_I32:
        lo = INT32_MIN;
        hi = INT32_MAX;
        break;
    case CALIB_FIELD_INT:
        lo = INT32_MIN; /* int is 32-bit on every host we build (asserted below) */
        hi = INT32_MAX;
        break;
    default:
        *why = "unsupported field type";
        return false;
    }
    if (errno == ERANGE || x < lo || x > hi) {
        *why = "out of range of the field's C type";
        return false;
    }
    if (type == CALIB_FIELD_U8) {
        uint8_t v = (uint8_t)x;
        memcpy(dst, &v, sizeof v);
    } else if (type == CALIB_FIELD_U16) {
        uint16_t v = (uint16_t)x;
        memcpy(dst, &v, sizeof v);
    } else if (type == CALIB_FIELD_U32) {
        uint32_t v = (uint32_t)x;
        memcpy(dst, &v, sizeof v);
    } else if (type == CALIB_FIELD_I32) {
        int32_t v = (int32_t)x;
        memcpy(dst, &v, sizeof v);
    } else {
        int v = (int)x;
        memcpy(dst, &v, sizeof v);
    }
    return true;
}

static int parse_value(const calib_field_t *fd, char *val, unsigned char *dst, char *why_buf, size_t why_len)
{
    if (fd->type == CALIB_FIELD_CHAR) {
        size_t n = strlen(val);
        if (n < 2 || val[0] != '"' || val[n - 1] != '"') {
            snprintf(why_buf, why_len, "expected a double-quoted string");
            return VEHICLE_LOAD_ERR_FORMAT;
        }
        val[n - 1] = '\0';
        const char *s = val + 1;
        if (strchr(s, '"') != NULL || strchr(s, '\\') != NULL) {
            snprintf(why_buf, why_len, "quotes and backslashes are not allowed inside the string");
            return VEHICLE_LOAD_ERR_FORMAT;
        }
        if (strlen(s) + 1u > fd->count) {
            snprintf(why_buf, why_len, "string longer than %u characters", (unsigned)fd->count - 1u);
            return VEHICLE_LOAD_ERR_FORMAT;
        }
        memset(dst, 0, fd->count);
        memcpy(dst, s, strlen(s));
        return VEHICLE_LOAD_OK;
    }
    size_t esz = elem_size(fd->type);
    unsigned got = 0;
    char *save = NULL;
    for (char *tok = strtok_r(val, " \t", &save); tok != NULL; tok = strtok_r(NULL, " \t", &save)) {
        if (got >= fd->count) {
            snprintf(why_buf, why_len, "expected %u value(s), got more", (unsigned)fd->count);
            return VEHICLE_LOAD_ERR_FORMAT;
        }
        const char *why = "";
        if (!store_number(fd->type, tok, dst + (size_t)got * esz, &why)) {
            snprintf(why_buf, why_len, "value %u '%.40s': %s", got + 1u, tok, why);
            return VEHICLE_LOAD_ERR_FORMAT;
        }
        got++;
    }
    if (got != fd->count) {
        snprintf(why_buf, why_len, "expected %u value(s), got %u", (unsigned)fd->count, got);
        return VEHICLE_LOAD_ERR_FORMAT;
    }
    return VEHICLE_LOAD_OK;
}

/* The calib.* key of the member at byte offset at of brake_calib_t, or NULL. */
static const char *calib_key_at(uint32_t at)
{
    for (unsigned i = 0; i < calib_field_count; i++) {
        if (calib_field_table[i].which == CALIB_FIELD_IN_CALIB && calib_field_table[i].offset == (size_t)at) {
            return calib_field_table[i].key;
        }
    }
    return NULL;
}

/* The VCU's start-up check of the calibration (calib_check_image). */
static int check_image(const char *shown, const vehicle_load_t *v, char *err, size_t err_len)
{
    const brake_calib_t *c = &v->calib;
    switch (calib_check_image(c)) {
    case CALIB_IMAGE_OK:
        return VEHICLE_LOAD_OK;
    case CALIB_IMAGE_MAGIC:
        snprintf(err, err_len, "%s: calib.magic: 0x%08x is not CALIB_MAGIC 0x%08x", shown, (unsigned)c->magic,
                 (unsigned)CALIB_MAGIC);
        break;
    case CALIB_IMAGE_LAYOUT:
        snprintf(err, err_len, "%s: calib.layout_version: %u, this build reads layout %u: regenerate the image",
                 shown, (unsigned)c->layout_version, (unsigned)CALIB_LAYOUT_VERSION);
        break;
    case CALIB_IMAGE_LENGTH:
        snprintf(err, err_len, "%s: calib.length_bytes: %u, sizeof(brake_calib_t) is %u", shown,
                 (unsigned)c->length_bytes, (unsigned)sizeof(brake_calib_t));
        break;
    default:
        snprintf(err, err_len,
                 "%s: calib.crc32: 0x%08x does not match the calibration's bytes (CRC-32 0x%08x): edited by hand? "
                 "regenerate it with tools/gen_tables.py --image",
                 shown, (unsigned)c->crc32, (unsigned)calib_check_crc32(c));
        break;
    }
    return VEHICLE_LOAD_ERR_REJECTED;
}

static int check_accepted(const char *shown, vehicle_load_t *v, char *err, size_t err_len)
{
    int rc = check_image(shown, v, err, err_len);
    if (rc != VEHICLE_LOAD_OK) {
        return rc;
    }
    brake_ctrl_t st;
    rc = brake_ctrl_init(&st, &v->calib);
    if (rc != BRAKE_OK) {
        uint32_t at = CALIB_CHECK_FIELD_NONE;
        (void)calib_check_field(&v->calib, &at);
        const char *key = calib_key_at(at);
        snprintf(err, err_len, "%s: %s: refused by the firmware's calib_check (brake_ctrl_init error %d)", shown,
                 key != NULL ? key : "calib", rc);
        return VEHICLE_LOAD_ERR_REJECTED;
    }
    plant_t pl;
    if (plant_init(&pl, &v->plant, 0.0, 0.5, 1.0, 0.0) != PLANT_OK) {
        snprintf(err, err_len, "%s: plant: physical parameters rejected by plant_init", shown);
        return VEHICLE_LOAD_ERR_REJECTED;
    }
    return VEHICLE_LOAD_OK;
}

int vehicle_load_image(const char *image_path, const char *shown, vehicle_load_t *v, char *err, size_t err_len)
{
    FILE *f = fopen(image_path, "r");
    if (f == NULL) {
        snprintf(err, err_len, "%s: image: cannot open (%s)", shown, strerror(errno));
        return VEHICLE_LOAD_ERR_NOT_FOUND;
    }
    int rc = vehicle_load_image_stream(f, shown, v, err, err_len);
    fclose(f);
    return rc;
}

int vehicle_load_image_stream(FILE *f, const char *shown, vehicle_load_t *v, char *err, size_t err_len)
{
    static char line[VEHICLE_LOAD_LINE_MAX];
    static bool seen[VEHICLE_LOAD_MAX_FIELDS];
    if (calib_field_count > VEHICLE_LOAD_MAX_FIELDS) {
        snprintf(err, err_len, "%s: image: %u fields exceed VEHICLE_LOAD_MAX_FIELDS", shown, calib_field_count);
        return VEHICLE_LOAD_ERR_FORMAT;
    }
    memset(seen, 0, sizeof seen);
    memset(&v->calib, 0, sizeof v->calib);
    memset(&v->plant, 0, sizeof v->plant);
    unsigned long lineno = 0;
    int rc = VEHICLE_LOAD_OK;
    while (rc == VEHICLE_LOAD_OK && fgets(line, sizeof line, f) != NULL) {
        lineno++;
        if (strchr(line, '\n') == NULL && !feof(f)) {
            snprintf(err, err_len, "%s:%lu: image: line too long", shown, lineno);
            rc = VEHICLE_LOAD_ERR_FORMAT;
            break;
        }
        char *s = trim(line);
        if (*s == '\0' || *s == '#') {
            continue;
        }
        char *eq = strchr(s, '=');
        if (eq == NULL) {
            snprintf(err, err_len, "%s:%lu: image: expected 'key = value'", shown, lineno);
            rc = VEHICLE_LOAD_ERR_FORMAT;
            break;
        }
        *eq = '\0';
        char *key = trim(s);
        char *val = trim(eq + 1);
        unsigned idx = calib_field_count;
        for (unsigned i = 0; i < calib_field_count; i++) {
            if (strcmp(calib_field_table[i].key, key) == 0) {
                idx = i;
                break;
            }
        }
        if (idx == calib_field_count) {
            snprintf(err, err_len, "%s:%lu: %.80s: unknown key", shown, lineno, key);
            rc = VEHICLE_LOAD_ERR_FORMAT;
            break;
        }
        if (seen[idx]) {
            snprintf(err, err_len, "%s:%lu: %s: given twice", shown, lineno, key);
            rc = VEHICLE_LOAD_ERR_FORMAT;
            break;
        }
        seen[idx] = true;
        const calib_field_t *fd = &calib_field_table[idx];
        unsigned char *base = fd->which == CALIB_FIELD_IN_CALIB ? (unsigned char *)&v->calib
                                                                : (unsigned char *)&v->plant;
        size_t limit = fd->which == CALIB_FIELD_IN_CALIB ? sizeof v->calib : sizeof v->plant;
        if (elem_size(fd->type) == 0u || fd->offset + elem_size(fd->type) * fd->count > limit) {
            snprintf(err, err_len, "%s:%lu: %s: field descriptor does not fit the struct", shown, lineno, key);
            rc = VEHICLE_LOAD_ERR_FORMAT;
            break;
        }
        char why[160];
        if (parse_value(fd, val, base + fd->offset, why, sizeof why) != VEHICLE_LOAD_OK) {
            snprintf(err, err_len, "%s:%lu: %s: %s", shown, lineno, key, why);
            rc = VEHICLE_LOAD_ERR_FORMAT;
        }
    }
    if (rc != VEHICLE_LOAD_OK) {
        return rc;
    }
    for (unsigned i = 0; i < calib_field_count; i++) {
        if (!seen[i]) {
            snprintf(err, err_len, "%s: %s: missing", shown, calib_field_table[i].key);
            return VEHICLE_LOAD_ERR_FORMAT;
        }
    }
    snprintf(v->name, sizeof v->name, "%s", shown);
    snprintf(v->source, sizeof v->source, "%s", shown);
    return check_accepted(shown, v, err, err_len);
}

/* The root is found at run time, not compiled in, so that a built checkout
 * still works after it has been moved or copied. */
int vehicle_load_root(char *buf, size_t n)
{
    const char *env = getenv("BRAKE_ROOT");
    if (env != NULL && *env != '\0') {
        if (strlen(env) >= n) {
            return VEHICLE_LOAD_ERR_NOT_FOUND;
        }
        snprintf(buf, n, "%s", env);
        return VEHICLE_LOAD_OK;
    }
    if (n < 2u) {
        return VEHICLE_LOAD_ERR_NOT_FOUND;
    }
    ssize_t len = readlink("/proc/self/exe", buf, n - 1u);
    if (len <= 0 || (size_t)len >= n - 1u) {
        return VEHICLE_LOAD_ERR_NOT_FOUND;
    }
    buf[len] = '\0';
    char probe[VEHICLE_LOAD_PATH_LEN + 32];
    for (;;) {
        char *slash = strrchr(buf, '/');
        if (slash == NULL) {
            return VEHICLE_LOAD_ERR_NOT_FOUND;
        }
        *slash = '\0';
        snprintf(probe, sizeof probe, "%s/tools/gen_tables.py", buf);
        if (access(probe, R_OK) == 0) {
            if (*buf == '\0') {
                snprintf(buf, n, "/");
            }
            return VEHICLE_LOAD_OK;
        }
        if (*buf == '\0') {
            return VEHICLE_LOAD_ERR_NOT_FOUND;
        }
    }
}

static const char *pick_python(const char *root, char *buf, size_t n)
{
    const char *env = getenv("BRAKE_PYTHON");
    if (env != NULL && *env != '\0') {
        return env;
    }
    snprintf(buf, n, "%s/build/venv/bin/python3", root);
    if (access(buf, X_OK) == 0) {
        return buf;
    }
    return "python3";
}

/* Last non-empty line of the generator's stderr: its one-line error. */
static void last_line(char *text, char *out, size_t n)
{
    char *best = NULL;
    char *save = NULL;
    for (char *l = strtok_r(text, "\n", &save); l != NULL; l = strtok_r(NULL, "\n", &save)) {
        if (*trim(l) != '\0') {
            best = trim(l);
        }
    }
    snprintf(out, n, "%s", best != NULL ? best : "");
}

/* v->source: the source, then " --set K=V" per override (cut at the buffer's end). */
static void set_source(vehicle_load_t *v, const char *source, const char *const *sets, size_t n)
{
    snprintf(v->source, sizeof v->source, "%s", source);
    for (size_t i = 0u; i < n; i++) {
        const size_t used = strlen(v->source);
        snprintf(v->source + used, sizeof v->source - used, " --set %s", sets[i]);
    }
}

static int run_generator(const char *src, const char *const *sets, size_t nsets, vehicle_load_t *v, char *err,
                         size_t err_len)
{
    if (nsets > VEHICLE_LOAD_SETS_MAX) {
        snprintf(err, err_len, "--set: at most %d overrides", VEHICLE_LOAD_SETS_MAX);
        return VEHICLE_LOAD_ERR_FORMAT;
    }
    char root[VEHICLE_LOAD_PATH_LEN];
    char pybuf[VEHICLE_LOAD_PATH_LEN + 64];
    char script[VEHICLE_LOAD_PATH_LEN + 64];
    if (vehicle_load_root(root, sizeof root) != VEHICLE_LOAD_OK) {
        snprintf(err, err_len,
                 "%s: vehicle: tools/gen_tables.py not found above this program (set BRAKE_ROOT to the checkout)", src);
        return VEHICLE_LOAD_ERR_GENERATOR;
    }
    snprintf(script, sizeof script, "%s/tools/gen_tables.py", root);
    if (access(script, R_OK) != 0) {
        snprintf(err, err_len, "%s: vehicle: %s not found (BRAKE_ROOT must name the checkout)", src, script);
        return VEHICLE_LOAD_ERR_GENERATOR;
    }
    const char *py = pick_python(root, pybuf, sizeof pybuf);
    const char *tmpdir = getenv("TMPDIR");
    char image[VEHICLE_LOAD_NAME_LEN + 32];
    snprintf(image, sizeof image, "%s/brake_image_XXXXXX", (tmpdir != NULL && *tmpdir != '\0') ? tmpdir : "/tmp");
    int fd = mkstemp(image);
    if (fd < 0) {
        snprintf(err, err_len, "%s: vehicle: cannot create a temporary image (%s)", src, strerror(errno));
        return VEHICLE_LOAD_ERR_GENERATOR;
    }
    close(fd);
    int pipefd[2];
    if (pipe(pipefd) != 0) {
        (void)unlink(image);
        snprintf(err, err_len, "%s: vehicle: pipe failed (%s)", src, strerror(errno));
        return VEHICLE_LOAD_ERR_GENERATOR;
    }
    fflush(NULL);
    pid_t pid = fork();
    if (pid < 0) {
        close(pipefd[0]);
        close(pipefd[1]);
        (void)unlink(image);
        snprintf(err, err_len, "%s: vehicle: fork failed (%s)", src, strerror(errno));
        return VEHICLE_LOAD_ERR_GENERATOR;
    }
    if (pid == 0) {
        close(pipefd[0]);
        (void)dup2(pipefd[1], STDERR_FILENO);
        (void)dup2(pipefd[1], STDOUT_FILENO);
        close(pipefd[1]);
        char *argv[6 + 2 * VEHICLE_LOAD_SETS_MAX];
        size_t na = 0u;
        argv[na++] = (char *)py;
        argv[na++] = script;
        argv[na++] = (char *)"--image";
        argv[na++] = image;
        argv[na++] = (char *)src;
        for (size_t i = 0u; i < nsets; i++) {
            argv[na++] = (char *)"--set";
            argv[na++] = (char *)sets[i];
        }
        argv[na] = NULL;
        execvp(py, argv);
        fprintf(stderr, "%s: vehicle: cannot run %s (%s)\n", src, py, strerror(errno));
        _exit(127);
    }
    close(pipefd[1]);
    static char out[VEHICLE_LOAD_GEN_ERR_MAX];
    size_t used = 0;
    for (;;) {
        char chunk[512];
        ssize_t r = read(pipefd[0], chunk, sizeof chunk);
        if (r < 0 && errno == EINTR) {
            continue;
        }
        if (r <= 0) {
            break;
        }
        size_t take = (size_t)r;
        if (used + take >= sizeof out) {
            /* keep the tail: the error line is last */
            size_t keep = sizeof out / 2;
            if (used > keep) {
                memmove(out, out + used - keep, keep);
                used = keep;
            }
            if (take >= sizeof out - used) {
                take = sizeof out - used - 1;
            }
        }
        memcpy(out + used, chunk, take);
        used += take;
    }
    out[used] = '\0';
    close(pipefd[0]);
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        (void)unlink(image);
        char msg[512];
        last_line(out, msg, sizeof msg);
        if (msg[0] != '\0') {
            snprintf(err, err_len, "%s", msg);
        } else {
            snprintf(err, err_len, "%s: vehicle: generator failed (status %d)", src, status);
        }
        return VEHICLE_LOAD_ERR_GENERATOR;
    }
    int rc = vehicle_load_image(image, src, v, err, err_len);
    (void)unlink(image);
    if (rc == VEHICLE_LOAD_OK) {
        set_source(v, src, sets, nsets);
    }
    return rc;
}

int vehicle_load(const char *name_or_path, vehicle_load_t *v, char *err, size_t err_len)
{
    return vehicle_load_with(name_or_path, NULL, 0u, v, err, err_len);
}

int vehicle_load_with(const char *name_or_path, const char *const *sets, size_t n, vehicle_load_t *v, char *err,
                      size_t err_len)
{
    if (n > 0u && sets == NULL) {
        n = 0u;
    }
    if (name_or_path == NULL || *name_or_path == '\0') {
        snprintf(err, err_len, "--vehicle: empty name");
        return VEHICLE_LOAD_ERR_NOT_FOUND;
    }
    if (strlen(name_or_path) >= VEHICLE_LOAD_NAME_LEN) {
        snprintf(err, err_len, "--vehicle: name or path longer than %d characters", VEHICLE_LOAD_NAME_LEN - 1);
        return VEHICLE_LOAD_ERR_NOT_FOUND;
    }
    char table_src[VEHICLE_LOAD_PATH_LEN + VEHICLE_LOAD_NAME_LEN + 16];
    char reg_src[VEHICLE_LOAD_NAME_LEN + 16];
    for (unsigned i = 0; i < vehicle_table_count; i++) {
        if (strcmp(vehicle_table[i].name, name_or_path) == 0) {
            if (n > 0u) {
                /* Overrides: compile the registry vehicle's source with them. */
                char root[VEHICLE_LOAD_PATH_LEN];
                if (vehicle_load_root(root, sizeof root) != VEHICLE_LOAD_OK) {
                    snprintf(err, err_len, "%s: --set: the checkout's tables/ not found (set BRAKE_ROOT)", name_or_path);
                    return VEHICLE_LOAD_ERR_NOT_FOUND;
                }
                snprintf(table_src, sizeof table_src, "%s/tables/%s.toml", root, name_or_path);
                const int rc = run_generator(table_src, sets, n, v, err, err_len);
                if (rc == VEHICLE_LOAD_OK) {
                    snprintf(v->name, sizeof v->name, "%s", name_or_path);
                    snprintf(reg_src, sizeof reg_src, "tables/%s.toml", name_or_path);
                    set_source(v, reg_src, sets, n);
                }
                return rc;
            }
            /* Byte for byte, padding included: the CRC covers the bytes. */
            memcpy(&v->calib, vehicle_table[i].calib, sizeof v->calib);
            v->plant = *vehicle_table[i].plant;
            snprintf(v->name, sizeof v->name, "%s", name_or_path);
            snprintf(reg_src, sizeof reg_src, "tables/%s.toml", name_or_path);
            set_source(v, reg_src, NULL, 0u);
            return check_accepted(name_or_path, v, err, err_len);
        }
    }
    if (access(name_or_path, R_OK) != 0) {
        snprintf(err, err_len, "%s: vehicle: not a known vehicle name and not a readable file (%s)", name_or_path,
                 strerror(errno));
        return VEHICLE_LOAD_ERR_NOT_FOUND;
    }
    int rc;
    if (ends_with(name_or_path, ".cal")) {
        if (n > 0u) {
            snprintf(err, err_len, "%s: --set: needs a calibration source (.toml) or a vehicle name, not an image",
                     name_or_path);
            return VEHICLE_LOAD_ERR_FORMAT;
        }
        rc = vehicle_load_image(name_or_path, name_or_path, v, err, err_len);
    } else {
        rc = run_generator(name_or_path, sets, n, v, err, err_len);
    }
    if (rc == VEHICLE_LOAD_OK) {
        set_source(v, name_or_path, sets, n);
    }
    return rc;
}

void vehicle_load_reseal(vehicle_load_t *v)
{
    if (v != NULL) {
        v->calib.crc32 = calib_check_crc32(&v->calib);
    }
}

const char *vehicle_load_python(const char *root, char *buf, size_t n)
{
    return pick_python(root, buf, n);
}
