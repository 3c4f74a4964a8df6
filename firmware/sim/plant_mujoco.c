/* The MuJoCo plant: see plant_mujoco.h. Compiled with UK_HAVE_MUJOCO when the Makefile found the
 * mujoco Python package (its libmujoco.so.<version> and headers); otherwise only the message. */
#include "plant_mujoco.h"

#include <stdio.h>

#ifdef UK_HAVE_MUJOCO

#include <math.h>
#include <mujoco/mujoco.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static const double UK_TWO_PI = 6.283185307179586;
/* At rest: every velocity below this (rad/s, m/s). MuJoCo's soft contacts never quite stop: the
 * robot creeps at ~1e-5 rad/s of pitch, which would make each run depend on how long the robot
 * had waited for it, i.e. on the host's timing. A robot at rest with its motors off is held. */
static const double UK_REST = 1e-4;
static const double UK_SETTLE_MIN_S = 0.1, UK_SETTLE_MAX_S = 10.0;
static const char *const UK_SIDE[2] = {"left", "right"};

/* The model, its data, what the plant reads from them, and the states of the last two steps. */
struct uk_mujoco {
    const char *path;
    mjModel *m;
    mjData *d;
    int ctrl[2]; /* actuator ids of motor_left, motor_right */
    int hinge_qpos[2], hinge_dof[2];
    int free_qpos, free_dof; /* the chassis' free joint */
    double wheel_pos[2][3];  /* wheel body origins in the chassis frame, m */
    double radius_m[2];      /* tyre radii */
    double deadband[2];
    int32_t counts_per_rev;
    int polarity[2];
    uk_world_state before, last; /* the step before the last, and the last */
    uk_mujoco_counters counters;
};

/* Id of the object of `type` called `name`, or -1 after a message naming the file and the name. */
static int object_id(const uk_mujoco *mj, int type, const char *kind, const char *name)
{
    int id = mj_name2id(mj->m, type, name);
    if (id < 0) fprintf(stderr, "uk_sim: %s: %s: no %s of that name\n", mj->path, name, kind);
    return id;
}

/* The values of the <custom> numeric `name`, which must hold `size` of them; NULL after a
 * message. */
static const mjtNum *numeric(const uk_mujoco *mj, const char *name, int size)
{
    int id = object_id(mj, mjOBJ_NUMERIC, "numeric", name);
    if (id < 0) return NULL;
    if (mj->m->numeric_size[id] != size) {
        fprintf(stderr, "uk_sim: %s: numeric %s: expected %d values, got %d\n", mj->path, name,
                size, mj->m->numeric_size[id]);
        return NULL;
    }
    return mj->m->numeric_data + mj->m->numeric_adr[id];
}

/* Read uk_deadband, uk_counts_per_rev and uk_encoder_polarity; -1 after a message on a bad one. */
static int read_numerics(uk_mujoco *mj)
{
    const mjtNum *db = numeric(mj, "uk_deadband", 2);
    const mjtNum *cpr = numeric(mj, "uk_counts_per_rev", 1);
    const mjtNum *pol = numeric(mj, "uk_encoder_polarity", 2);
    if (!db || !cpr || !pol) return -1;
    if (!(cpr[0] >= 1 && cpr[0] <= 1e7 && cpr[0] == floor(cpr[0]))) {
        fprintf(stderr,
                "uk_sim: %s: numeric uk_counts_per_rev: expected an integer 1..1e7, got %g\n",
                mj->path, cpr[0]);
        return -1;
    }
    mj->counts_per_rev = (int32_t)cpr[0];
    for (int w = 0; w < 2; w++) {
        if (!(db[w] >= 0 && db[w] < 1)) {
            fprintf(stderr, "uk_sim: %s: numeric uk_deadband (%s): expected 0 <= d < 1, got %g\n",
                    mj->path, UK_SIDE[w], db[w]);
            return -1;
        }
        if (pol[w] != 1 && pol[w] != -1) {
            fprintf(stderr,
                    "uk_sim: %s: numeric uk_encoder_polarity (%s): expected 1 or -1, got %g\n",
                    mj->path, UK_SIDE[w], pol[w]);
            return -1;
        }
        mj->deadband[w] = db[w];
        mj->polarity[w] = (int)pol[w];
    }
    return 0;
}

/* Find the chassis' free joint, each wheel's hinge, motor and tyre; -1 after a message. */
static int read_names(uk_mujoco *mj)
{
    const mjModel *m = mj->m;
    int chassis = object_id(mj, mjOBJ_BODY, "body", "chassis");
    if (chassis < 0) return -1;
    int free_joint = m->body_jntadr[chassis];
    if (free_joint < 0 || m->jnt_type[free_joint] != mjJNT_FREE) {
        fprintf(stderr, "uk_sim: %s: chassis: expected a free joint first in the body\n", mj->path);
        return -1;
    }
    mj->free_qpos = m->jnt_qposadr[free_joint];
    mj->free_dof = m->jnt_dofadr[free_joint];
    for (int w = 0; w < 2; w++) {
        char name[32];
        snprintf(name, sizeof(name), "wheel_%s", UK_SIDE[w]);
        int body = object_id(mj, mjOBJ_BODY, "body", name);
        snprintf(name, sizeof(name), "hinge_%s", UK_SIDE[w]);
        int hinge = object_id(mj, mjOBJ_JOINT, "joint", name);
        snprintf(name, sizeof(name), "motor_%s", UK_SIDE[w]);
        int motor = object_id(mj, mjOBJ_ACTUATOR, "actuator", name);
        snprintf(name, sizeof(name), "tyre_%s", UK_SIDE[w]);
        int tyre = object_id(mj, mjOBJ_GEOM, "geom", name);
        if (body < 0 || hinge < 0 || motor < 0 || tyre < 0) return -1;
        if (m->body_parentid[body] != chassis || m->jnt_type[hinge] != mjJNT_HINGE ||
            m->actuator_trntype[motor] != mjTRN_JOINT || m->actuator_trnid[2 * motor] != hinge) {
            fprintf(stderr,
                    "uk_sim: %s: wheel_%s: expected a child body of chassis on hinge_%s, driven by "
                    "motor_%s\n",
                    mj->path, UK_SIDE[w], UK_SIDE[w], UK_SIDE[w]);
            return -1;
        }
        mj->ctrl[w] = motor;
        mj->hinge_qpos[w] = m->jnt_qposadr[hinge];
        mj->hinge_dof[w] = m->jnt_dofadr[hinge];
        memcpy(mj->wheel_pos[w], m->body_pos + 3 * body, sizeof(mj->wheel_pos[w]));
        mj->radius_m[w] = m->geom_size[3 * tyre];
    }
    return 0;
}

/* The state in the data now; the heading continues from the step before's across +-pi. The pose
 * comes from qpos, the state after the step (MuJoCo's xpos still holds the one before it). */
static void read_state(const uk_mujoco *mj, uk_world_state *s)
{
    const mjtNum *q = mj->d->qpos + mj->free_qpos, *v = mj->d->qvel + mj->free_dof;
    mjtNum quat[4] = {q[3], q[4], q[5], q[6]}, r[9];
    mju_normalize4(quat);
    mju_quat2Mat(r, quat); /* the chassis x axis in the world is (r[0], r[3], r[6]) */
    double yaw = atan2(r[3], r[0]);
    s->heading_rad = yaw + UK_TWO_PI * round((mj->before.heading_rad - yaw) / UK_TWO_PI);
    s->x_m = q[0];
    s->y_m = q[1];
    for (int w = 0; w < 2; w++) {
        s->angle_rad[w] = mj->d->qpos[mj->hinge_qpos[w]];
        s->rate_radps[w] = mj->d->qvel[mj->hinge_dof[w]];
        /* wheel centre velocity: the chassis origin's (v[0..2], world) plus omega x p, with the
         * free joint's angular velocity omega (v[3..5]) and p in the chassis frame */
        const double *p = mj->wheel_pos[w];
        double c[3] = {v[4] * p[2] - v[5] * p[1], v[5] * p[0] - v[3] * p[2],
                       v[3] * p[1] - v[4] * p[0]};
        double vx = v[0] + r[0] * c[0] + r[1] * c[1] + r[2] * c[2];
        double vy = v[1] + r[3] * c[0] + r[4] * c[1] + r[5] * c[2];
        s->slip_mps[w] = vx * r[0] + vy * r[3] - mj->radius_m[w] * s->rate_radps[w];
    }
}

/* CPU time of this thread, s. */
static double thread_cpu_s(void)
{
    struct timespec now;
    if (clock_gettime(CLOCK_THREAD_CPUTIME_ID, &now) != 0) return 0.0;
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}

/* True when every velocity of the model is below UK_REST. */
static int at_rest(const uk_mujoco *mj)
{
    for (int i = 0; i < mj->m->nv; i++)
        if (fabs(mj->d->qvel[i]) >= UK_REST) return 0;
    return 1;
}

/* Let the robot settle on the floor with its motors off: at least UK_SETTLE_MIN_S, then until it
 * is at rest (at most UK_SETTLE_MAX_S). */
static void settle(uk_mujoco *mj)
{
    double t_s = 0.0;
    while (t_s < UK_SETTLE_MAX_S && (t_s < UK_SETTLE_MIN_S || !at_rest(mj))) {
        mj_step(mj->m, mj->d);
        mj->counters.settle_steps++;
        t_s += mj->m->opt.timestep;
    }
}

/* Load and check the MJCF, let the robot settle; that state is both steps' state. */
uk_mujoco *uk_mujoco_open(const char *path)
{
    if (mj_version() != mjVERSION_HEADER) {
        fprintf(stderr, "uk_sim: libmujoco %s does not match the headers built against (%d)\n",
                mj_versionString(), mjVERSION_HEADER);
        return NULL;
    }
    uk_mujoco *mj = calloc(1, sizeof(*mj));
    if (!mj) {
        fprintf(stderr, "uk_sim: %s: out of memory\n", path);
        return NULL;
    }
    mj->path = path;
    char error[1000] = "";
    mj->m = mj_loadXML(path, NULL, error, sizeof(error));
    if (!mj->m) {
        for (char *c = error; *c; c++)
            if (*c == '\n') *c = ' ';
        for (size_t n = strlen(error); n > 0 && error[n - 1] == ' '; n--) error[n - 1] = '\0';
        fprintf(stderr, "uk_sim: %s: cannot load the MJCF: %s\n", path, error);
        uk_mujoco_close(mj);
        return NULL;
    }
    if (read_numerics(mj) != 0 || read_names(mj) != 0) {
        uk_mujoco_close(mj);
        return NULL;
    }
    if (!(mj->d = mj_makeData(mj->m))) {
        fprintf(stderr, "uk_sim: %s: cannot allocate the model's data\n", path);
        uk_mujoco_close(mj);
        return NULL;
    }
    if (mj->m->nkey > 0) {
        mj_resetDataKeyframe(mj->m, mj->d, 0); /* the rest uktool.world.physics settled to */
    } else {
        mj_forward(mj->m, mj->d);
        settle(mj);
    }
    mj_forward(mj->m, mj->d);
    read_state(mj, &mj->last);
    mj->before = mj->last;
    return mj;
}

/* Free the data and the model. */
void uk_mujoco_close(uk_mujoco *mj)
{
    if (!mj) return;
    if (mj->d) mj_deleteData(mj->d);
    if (mj->m) mj_deleteModel(mj->m);
    free(mj);
}

/* The model's timestep in nanoseconds. */
uint64_t uk_mujoco_step_ns(const uk_mujoco *mj)
{
    return (uint64_t)llround(mj->m->opt.timestep * 1e9);
}

/* One mj_step with the duties past the dead bands, as physics.py applies them, or none when the
 * motors are off and the robot is at rest; counts MuJoCo's resets on bad accelerations. */
void uk_mujoco_step(uk_mujoco *mj, const double duty[2])
{
    double ctrl[2];
    for (int w = 0; w < 2; w++)
        ctrl[w] = copysign(fmax(fabs(duty[w]) - mj->deadband[w], 0.0), duty[w]);
    mj->before = mj->last;
    if (ctrl[0] == 0.0 && ctrl[1] == 0.0 && at_rest(mj)) {
        mj->counters.held_steps++;
        return;
    }
    for (int w = 0; w < 2; w++) mj->d->ctrl[mj->ctrl[w]] = ctrl[w];
    int bad = mj->d->warning[mjWARN_BADQACC].number;
    double t0 = thread_cpu_s();
    mj_step(mj->m, mj->d);
    mj->counters.cpu_s += thread_cpu_s() - t0;
    mj->counters.steps++;
    if (mj->d->warning[mjWARN_BADQACC].number != bad) mj->counters.resets++;
    read_state(mj, &mj->last);
}

/* Linear interpolation between the step before and the last step. */
void uk_mujoco_state_at(const uk_mujoco *mj, double frac, uk_world_state *out)
{
    const uk_world_state *a = &mj->before, *b = &mj->last;
    for (int w = 0; w < 2; w++) {
        out->angle_rad[w] = a->angle_rad[w] + (b->angle_rad[w] - a->angle_rad[w]) * frac;
        out->rate_radps[w] = a->rate_radps[w] + (b->rate_radps[w] - a->rate_radps[w]) * frac;
        out->slip_mps[w] = a->slip_mps[w] + (b->slip_mps[w] - a->slip_mps[w]) * frac;
    }
    out->x_m = a->x_m + (b->x_m - a->x_m) * frac;
    out->y_m = a->y_m + (b->y_m - a->y_m) * frac;
    out->heading_rad = a->heading_rad + (b->heading_rad - a->heading_rad) * frac;
}

/* Quantised, signed encoder count of one wheel. */
int64_t uk_mujoco_counts(const uk_mujoco *mj, const uk_world_state *s, int wheel)
{
    return mj->polarity[wheel] *
           (int64_t)floor(s->angle_rad[wheel] * mj->counts_per_rev / UK_TWO_PI);
}

/* Counters so far. */
uk_mujoco_counters uk_mujoco_get_counters(const uk_mujoco *mj)
{
    return mj->counters;
}

#else /* built without MuJoCo */

/* Say how to get a harness with MuJoCo. */
uk_mujoco *uk_mujoco_open(const char *path)
{
    fprintf(stderr,
            "uk_sim: --mjcf %s: this uk_sim was built without MuJoCo: install it (./dev setup, or "
            "pip install mujoco==4.1.0 into .venv) and rebuild (make -C firmware/sim)\n",
            path);
    return NULL;
}

/* Nothing to free. */
void uk_mujoco_close(uk_mujoco *mj)
{
    (void)mj;
}

/* Never reached: no model can be opened. */
uint64_t uk_mujoco_step_ns(const uk_mujoco *mj)
{
    (void)mj;
    return 1;
}

/* Never reached. */
void uk_mujoco_step(uk_mujoco *mj, const double duty[2])
{
    (void)mj;
    (void)duty;
}

/* Never reached. */
void uk_mujoco_state_at(const uk_mujoco *mj, double frac, uk_world_state *out)
{
    (void)mj;
    (void)frac;
    (void)out;
}

/* Never reached. */
int64_t uk_mujoco_counts(const uk_mujoco *mj, const uk_world_state *s, int wheel)
{
    (void)mj;
    (void)s;
    (void)wheel;
    return 0;
}

/* Never reached. */
uk_mujoco_counters uk_mujoco_get_counters(const uk_mujoco *mj)
{
    (void)mj;
    uk_mujoco_counters none = {0, 0, 0, 0, 0.0};
    return none;
}

#endif
