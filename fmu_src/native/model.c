/*
 * The model: validation, set-up, the step-size cache and the step (see model.h; the twin of
 * fmu_src/model.py).
 */
#include "model.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "laws.h"
#include "messages.h"

int model_validate(const double *r, const int *i, char *msg, size_t size) {
    /* substeps' max, declared in the interface table (MAX_VR_SUBSTEPS of interface.h): a step
     * takes that many substeps, and 2**31 - 1 of them never ends. Checked first, as the
     * pythonfmu FMU does. */
    if (i[VR_SUBSTEPS] > MAX_VR_SUBSTEPS) {
        char text[40];
        snprintf(text, sizeof text, "an integer from 1 to %d", MAX_VR_SUBSTEPS);
        return param_invalid_int(msg, size, VR_SUBSTEPS, i[VR_SUBSTEPS], text);
    }
    if (kernel_validate(r, i, msg, size) || law_validate(r, i, msg, size)) return 1;
    {   /* the set's conditioning, with the law's initial stiffness (model.validate) */
        const LawInfo *info = &LAWS_INFO[i[VR_BEARING_MODEL]];
        return kernel_validate_conditioning(r, i, law_initial_stiffness(r, i),
                                            info->stiffness_vr, info->n_stiffness, msg, size);
    }
}

size_t model_sizeof(void) { return sizeof(Model); }

void model_init(Model *md, const double *r, const int *i) {
    memset(md, 0, sizeof *md);
    memcpy(md->r, r, sizeof md->r);
    md->law = i[VR_BEARING_MODEL];
    kernel_init(&md->s, r, i);
    md->nonlinear = law_is_nonlinear(r, i);
    if (md->nonlinear) bearing_init(&md->bearing, r, i, &md->s);
    md->h = NAN;
}

static void budget_reason(const Model *md, int code, char *why, size_t size);

const char *model_select(Model *md, double h, char *why, size_t size) {
    int j, code = 0;
    char text[40];
    StepMap map, start;
    BearingMap bmap;
    double probe[N_OUTPUTS];
    if (!(h > 0.0 && isfinite(h))) {
        repr_double(h, text, sizeof text);
        snprintf(why, size, "communication step size %s must be positive and finite", text);
        return why;
    }
    for (j = 0; j < md->n_cache; j++)
        if (fabs(h - md->cache[j].h) <= RTOL_STEP * md->cache[j].h) break;
    if (j < md->n_cache) {  /* a hit moves to the front */
        double hc = md->cache[j].h;
        map = md->cache[j].map;
        start = md->cache[j].start;
        bmap = md->cache[j].bmap;
        memmove(&md->cache[1], &md->cache[0], (size_t)j * sizeof md->cache[0]);
        md->cache[0].h = hc;
        md->cache[0].map = map;
        md->cache[0].start = start;
        md->cache[0].bmap = bmap;
    } else {
        double hs = h / md->s.substeps;
        int bad = 0;
        memset(&map, 0, sizeof map);
        memset(&start, 0, sizeof start);
        memset(&bmap, 0, sizeof bmap);
        if (md->nonlinear) bad = bearing_maps(&md->bearing, h, &bmap);
        else bad = md->s.integrator == INTEGRATOR_EXACT ? kernel_exact_map(&md->s, hs, &map)
                                                        : kernel_newmark_map(&md->s, hs, &map);
        if (!bad && !md->nonlinear && md->s.integrator == INTEGRATOR_NEWMARK &&
            md->s.newmark_start == NEWMARK_AT_REST)
            bad = kernel_newmark_map_at_rest(&md->s, hs, &start);
        if (!bad) {  /* every coefficient of the map reaches the probe (model.py's select) */
            Model trial = *md;
            trial.current = map;
            trial.bcurrent = bmap;
            trial.h = h;
            for (j = 0; j < N_OUTPUTS; j++) probe[j] = 1.0;
            probe[VR_BEARING_SLIP_STATE - VR_FIRST_OUTPUT] = 0.0;  /* elastic, x_p = x_b */
            code = model_step(&trial, probe, 1.0, 1.0);
            bad = code != 0;
            for (j = 0; j < N_OUTPUTS; j++) if (!isfinite(probe[j])) bad = 1;
        }
        if (bad) {
            char reason[320];
            if (code == BEARING_CHATTER || code == BEARING_OVER_BUDGET) {
                Model trial = *md;  /* the reason reads the map of this step size */
                trial.bcurrent = bmap;
                budget_reason(&trial, code, reason, sizeof reason);
            } else if (bad == 2) {  /* bearings.py's StepBudget */
                char need[40], rho[40];
                snprintf(need, sizeof need, "%.3g", bmap.need);
                snprintf(rho, sizeof rho, "%.3g", md->bearing.rho);
                if (md->bearing.smooth)
                    snprintf(reason, sizeof reason, "it needs %s RK4 substeps of at most 1/(%d "
                             "rho) (rho = %s rad/s, the stiffest mode's), more than %d", need,
                             BW_RHO_STEPS, rho, MAX_SUBSTEPS);
                else
                    snprintf(reason, sizeof reason, "it needs %s event-detection substeps of at "
                             "most 1/rho (rho = %s rad/s, the stiffest mode's), more than %d",
                             need, rho, MAX_SUBSTEPS);
            } else {
                snprintf(reason, sizeof reason, "its discrete map is not finite");
            }
            repr_double(h, text, sizeof text);
            snprintf(why, size, "communication step size %s is unusable: %s; the step is "
                     "discarded", text, reason);
            return why;
        }
        memmove(&md->cache[1], &md->cache[0],
                (size_t)(md->n_cache < CACHE_SIZE ? md->n_cache : CACHE_SIZE - 1)
                * sizeof md->cache[0]);
        md->cache[0].h = h;
        md->cache[0].map = map;
        md->cache[0].start = start;
        md->cache[0].bmap = bmap;
        if (md->n_cache < CACHE_SIZE) md->n_cache++;
    }
    md->current = md->cache[0].map;
    md->start = md->cache[0].start;
    md->bcurrent = md->cache[0].bmap;
    md->h = md->cache[0].h;
    md->h_tol = RTOL_STEP * md->h;
    return NULL;
}

/* why a nonlinear bearing's step failed past its budget (bearings.py's _chatter and
 * smooth_stepper's over), without the words on the step */
static void budget_reason(const Model *md, int code, char *why, size_t size) {
    const Material *m = &md->bearing.mat;
    const LawInfo *info = &LAWS_INFO[md->law];
    char a[40], b[80], names[160];
    int j;
    if (code == BEARING_CHATTER) {
        names[0] = '\0';
        for (j = 0; j < info->n_strength; j++) {
            char value[40];
            size_t used = strlen(names);
            repr_double(md->r[info->strength_vr[j]], value, sizeof value);
            snprintf(names + used, sizeof names - used, "%s%s = %s", j ? ", " : "",
                     VARS[info->strength_vr[j]].name, value);
        }
        if (md->bearing.rigid || !(m->k_p > 0.0)) {
            repr_double(m->f_p, a, sizeof a);
            snprintf(b, sizeof b, "a strength F_p = %s N", a);
        } else {
            repr_double(m->f_p / m->k_p, a, sizeof a);
            snprintf(b, sizeof b, "an elastic range F_p/k_p = %s m", a);
        }
        snprintf(why, size, "the %s bearing changed state more than %d times in one step "
                 "(chatter: %s is too small to follow; %s)", info->name, MAX_EVENTS, b, names);
    } else {
        repr_double(m->z_max, a, sizeof a);
        repr_double(md->r[VR_BEARING_YIELD_FORCE], b, sizeof b);
        snprintf(why, size, "the Bouc-Wen bearing needed more than %ld RK4 substeps in one step "
                 "(its bound z_max = %s m is small for the motion; bearing.yield_force = %s)",
                 bearing_bw_budget(md->bcurrent.n), a, b);
    }
}

void model_failure(const Model *md, int code, double ag, double r, char *why, size_t size) {
    if (code == BEARING_CHATTER || code == BEARING_OVER_BUDGET) {
        char reason[320];
        budget_reason(md, code, reason, sizeof reason);
        snprintf(why, size, "%s; the step is discarded and the state kept", reason);
    } else {
        step_state_not_finite(why, size, ag, r);
    }
}

int model_step(const Model *md, double *out, double ag, double r) {
    if (md->nonlinear) return bearing_step(&md->bearing, &md->bcurrent, md->h, out, ag, r);
    return kernel_step(&md->s, &md->current, md->h, out, ag, r);
}

int model_first_step(const Model *md, double *out, double ag, double r) {
    if (md->nonlinear) return bearing_first_step(&md->bearing, &md->bcurrent, md->h, out, ag, r);
    if (md->s.integrator == INTEGRATOR_NEWMARK && md->s.newmark_start == NEWMARK_AT_REST)
        return kernel_first_step(&md->s, &md->start, &md->current, md->h, out, ag, r);
    return kernel_step(&md->s, &md->current, md->h, out, ag, r);
}
