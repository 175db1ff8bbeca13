/*
 * The sampler's C twin: see sampler.h. The JSON reader reads what json.dumps writes (and any
 * other valid JSON object); numbers go through strtod, which is correctly rounded in glibc and
 * in mingw's C99 stdio, so the samples are the bits Python's json.load reads.
 */
#include "sampler.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "messages.h"

typedef struct {
    const char *p, *end, *start;
} Cursor;

static void ws(Cursor *c) {
    while (c->p < c->end && (*c->p == ' ' || *c->p == '\t' || *c->p == '\n' || *c->p == '\r'))
        c->p++;
}

static int eat(Cursor *c, char ch) {
    ws(c);
    if (c->p < c->end && *c->p == ch) { c->p++; return 1; }
    return 0;
}

/* a string at the cursor; its characters (escapes reduced to the escaped character, \uXXXX
 * kept as written) into out if out is given */
static int string(Cursor *c, char *out, size_t size) {
    size_t n = 0;
    if (!eat(c, '"')) return 0;
    while (c->p < c->end && *c->p != '"') {
        char ch = *c->p++;
        if ((unsigned char)ch < 0x20) return 0;
        if (ch == '\\') {
            if (c->p >= c->end) return 0;
            ch = *c->p++;
        }
        if (out && n + 1 < size) out[n++] = ch;
    }
    if (out && size) out[n] = '\0';
    if (c->p >= c->end) return 0;
    c->p++;
    return 1;
}

static int digits(Cursor *c) {
    const char *from = c->p;
    while (c->p < c->end && *c->p >= '0' && *c->p <= '9') c->p++;
    return c->p > from;
}

static int literal(Cursor *c, const char *word) {
    size_t n = strlen(word);
    if ((size_t)(c->end - c->p) < n || strncmp(c->p, word, n) != 0) return 0;
    c->p += n;
    return 1;
}

/* a JSON number (and Python's NaN, Infinity, -Infinity) into x */
static int number(Cursor *c, double *x) {
    const char *from;
    ws(c);
    from = c->p;
    if (literal(c, "NaN")) { *x = NAN; return 1; }
    if (literal(c, "Infinity")) { *x = INFINITY; return 1; }
    if (literal(c, "-Infinity")) { *x = -INFINITY; return 1; }
    if (c->p < c->end && *c->p == '-') c->p++;
    if (c->p < c->end && *c->p == '0') c->p++;
    else if (!digits(c)) return 0;
    if (c->p < c->end && *c->p == '.') { c->p++; if (!digits(c)) return 0; }
    if (c->p < c->end && (*c->p == 'e' || *c->p == 'E')) {
        c->p++;
        if (c->p < c->end && (*c->p == '+' || *c->p == '-')) c->p++;
        if (!digits(c)) return 0;
    }
    *x = strtod(from, NULL);  /* the text is NUL-terminated after the whole file */
    return 1;
}

static int value(Cursor *c, int depth) {  /* any value, skipped */
    double x;
    ws(c);
    if (c->p >= c->end || depth > 64) return 0;
    if (*c->p == '"') return string(c, NULL, 0);
    if (*c->p == '[' || *c->p == '{') {
        char close = *c->p == '[' ? ']' : '}';
        int object = close == '}';
        c->p++;
        if (eat(c, close)) return 1;
        do {
            if (object && !(string(c, NULL, 0) && eat(c, ':'))) return 0;
            if (!value(c, depth + 1)) return 0;
        } while (eat(c, ','));
        return eat(c, close);
    }
    if (literal(c, "true") || literal(c, "false") || literal(c, "null")) return 1;
    return number(c, &x);
}

/* the array of numbers at the cursor: counted (out NULL) or read into out */
static int numbers(Cursor *c, double *out, size_t *n) {
    double x;
    *n = 0;
    if (!eat(c, '[')) return 0;
    if (eat(c, ']')) return 1;
    do {
        if (!number(c, &x)) return 0;
        if (out) out[*n] = x;
        (*n)++;
    } while (eat(c, ','));
    return eat(c, ']');
}

static int fail(char *msg, size_t size, const char *path, const char *why, const Cursor *c) {
    if (c)
        snprintf(msg, size, "%s: cannot be read (%s at character %ld)", path, why,
                 (long)(c->p - c->start));
    else
        snprintf(msg, size, "%s: cannot be read (%s)", path, why);
    return 1;
}

static char *read_file(const char *path, size_t *len, SamplerAlloc alloc, SamplerFree release) {
    FILE *f = fopen(path, "rb");
    char *text = NULL;
    long size;
    if (!f) return NULL;
    if (fseek(f, 0, SEEK_END) == 0 && (size = ftell(f)) >= 0 && fseek(f, 0, SEEK_SET) == 0 &&
        (text = (char *)alloc((size_t)size + 1, 1)) != NULL) {
        if (fread(text, 1, (size_t)size, f) != (size_t)size) { release(text); text = NULL; }
        else { text[size] = '\0'; *len = (size_t)size; }
    }
    fclose(f);
    return text;
}

int record_read(const char *path, SampledRecord *rec, SamplerAlloc alloc, SamplerFree release,
                char *msg, size_t size) {
    char key[16], source[256], dt_text[40];
    size_t len = 0, n = 0, k;
    const char *accel_at = NULL;
    int has_dt = 0, ok = 1;
    double dt = 0.0;
    Cursor c;
    char *text = read_file(path, &len, alloc, release);
    memset(rec, 0, sizeof *rec);
    if (!text) return fail(msg, size, path, "the file cannot be opened or read", NULL);
    c.p = c.start = text;
    c.end = text + len;
    snprintf(source, sizeof source, "%s", path);  /* Record.from_json: "source", else path */
    if (!eat(&c, '{')) ok = 0;
    else if (!eat(&c, '}')) {
        do {
            if (!(string(&c, key, sizeof key) && eat(&c, ':'))) { ok = 0; break; }
            ws(&c);
            if (strcmp(key, "dt") == 0) ok = has_dt = number(&c, &dt);
            else if (strcmp(key, "source") == 0 && c.p < c.end && *c.p == '"')
                ok = string(&c, source, sizeof source);
            else if (strcmp(key, "accel") == 0) { accel_at = c.p; ok = numbers(&c, NULL, &n); }
            else ok = value(&c, 0);
        } while (ok && eat(&c, ','));
        ok = ok && eat(&c, '}');
    }
    ws(&c);
    if (!ok || c.p != c.end) {
        fail(msg, size, path, "not a JSON object of numbers", &c);
        release(text);
        return 1;
    }
    if (!has_dt || !accel_at) {
        fail(msg, size, path, has_dt ? "no \"accel\"" : "no \"dt\"", NULL);
        release(text);
        return 1;
    }
    /* sampler.Record's checks, in its order and words */
    if (!(dt > 0.0 && isfinite(dt))) {
        repr_double(dt, dt_text, sizeof dt_text);
        snprintf(msg, size, "%s: dt = %s must be a positive number of seconds", source, dt_text);
        release(text);
        return 1;
    }
    if (n < 2) {
        snprintf(msg, size, "%s: holds %lu sample(s); a record needs two", source,
                 (unsigned long)n);
        release(text);
        return 1;
    }
    rec->accel = (double *)alloc(n, sizeof(double));
    if (!rec->accel) {
        release(text);
        return fail(msg, size, path, "out of memory", NULL);
    }
    c.p = accel_at;
    numbers(&c, rec->accel, &n);
    release(text);
    rec->dt = dt;
    rec->n = n;
    rec->t_end = (double)(n - 1) * dt;
    for (k = 0; k < n; k++) {
        double a = fabs(rec->accel[k]);
        if (!isfinite(a)) {
            snprintf(msg, size, "%s: a sample is not finite", source);
            release(rec->accel);
            memset(rec, 0, sizeof *rec);
            return 1;
        }
        if (a > rec->pga) rec->pga = a;
    }
    return 0;
}

/* Record.at: x = t / dt; within SNAP of the sample k = round(x) (ties to even, as Python's
 * round, in the default rounding mode) that sample, else the line between the samples around
 * x, 0 outside the record */
double record_at(const SampledRecord *rec, double scale, double t) {
    double x = t / rec->dt, k = nearbyint(x), i, a0;
    if (fabs(x - k) <= SAMPLER_SNAP)
        return k >= 0.0 && k < (double)rec->n ? scale * rec->accel[(size_t)k] : 0.0;
    i = floor(x);
    if (!(i >= 0.0 && i < (double)(rec->n - 1))) return 0.0;
    a0 = scale * rec->accel[(size_t)i];
    return a0 + (x - i) * (scale * rec->accel[(size_t)i + 1] - a0);
}

/* Record.slope_at: the segment holding [t, t + dt) (a time within SNAP of a sample starts that
 * sample's segment), 0 from the last sample on and before the first */
double record_slope_at(const SampledRecord *rec, double scale, double t) {
    double x = t / rec->dt, k = nearbyint(x), i = fabs(x - k) <= SAMPLER_SNAP ? k : floor(x);
    size_t j;
    if (!(i >= 0.0 && i < (double)(rec->n - 1))) return 0.0;
    j = (size_t)i;
    return (scale * rec->accel[j + 1] - scale * rec->accel[j]) / rec->dt;
}
