/*
 * DAQP on the levels stepstack recorded (benches/hqp_replay.rs writes
 * them): one hierarchical least-distance problem per tick, min ½‖x‖² under
 * the levels in priority order, each level's rows soft below the first.
 * Built and run by scripts/compare-daqp.sh against DAQP's own C sources;
 * DAQP itself is not part of this repository.
 *
 *   driver FILE.levels OUT_PREFIX
 *
 * solves every tick once with a workspace set up at the first tick (the
 * LDP is re-formed from the new rows every tick, the active set starts
 * from the equalities: a cold start), appends one line of per-tick times
 * (µs, update of the LDP plus the solve) to OUT_PREFIX.times and writes
 * the solutions (n doubles per tick) to OUT_PREFIX.x. Settings: per-row
 * soft weights 1e-8, rho_soft 1e-8, cycle_tol 100; an all-zero row (a
 * zero-force row of a sole in contact, an unused task row) becomes an
 * inactive inequality.
 */
#include <stdio.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>
#include <time.h>
#include <math.h>

#include "api.h"
#include "utils.h"

static uint32_t read_u32(FILE *f){
    uint32_t v;
    if(fread(&v, 4, 1, f) != 1){ fprintf(stderr, "short file\n"); exit(1); }
    return v;
}

static void read_f64(FILE *f, double *out, size_t count){
    if(fread(out, 8, count, f) != count){ fprintf(stderr, "short file\n"); exit(1); }
}

static double now_us(void){
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e6 + t.tv_nsec * 1e-3;
}

static double bound(double v){
    if(v > DAQP_INF) return DAQP_INF;
    if(v < -DAQP_INF) return -DAQP_INF;
    return v;
}

int main(int argc, char **argv){
    if(argc != 3){ fprintf(stderr, "usage: %s FILE.levels OUT_PREFIX\n", argv[0]); return 2; }
    FILE *in = fopen(argv[1], "rb");
    if(!in){ perror(argv[1]); return 1; }
    char magic[4];
    if(fread(magic, 1, 4, in) != 4 || memcmp(magic, "HQPL", 4)){ fprintf(stderr, "not a level recording\n"); return 1; }
    read_u32(in);
    const int n = read_u32(in), levels = read_u32(in), ticks = read_u32(in);
    int *equalities = malloc(levels * sizeof(int)), *inequalities = malloc(levels * sizeof(int));
    int m = 0;
    for(int k = 0; k < levels; k++){
        equalities[k] = read_u32(in);
        inequalities[k] = read_u32(in);
        m += equalities[k] + inequalities[k];
    }
    double *A = malloc((size_t)m * n * sizeof(double));
    double *bu = malloc(m * sizeof(double)), *bl = malloc(m * sizeof(double));
    double *scratch = malloc((size_t)m * n * sizeof(double));
    int *sense = malloc(m * sizeof(int)), *cold = malloc(m * sizeof(int));
    int *break_points = malloc(levels * sizeof(int));
    double *rho = malloc(m * sizeof(double));
    double *solutions = malloc((size_t)ticks * n * sizeof(double));
    double *times = malloc(ticks * sizeof(double));
    int *flags = malloc(ticks * sizeof(int));
    double **tick_data = malloc(ticks * sizeof(double *));

    /* Read every tick first (the timing covers the solver only). */
    size_t tick_size = 0;
    for(int k = 0; k < levels; k++) tick_size += (size_t)(equalities[k] + inequalities[k]) * n + equalities[k] + 2 * inequalities[k];
    double *times_s = malloc(ticks * sizeof(double));
    for(int t = 0; t < ticks; t++){
        read_f64(in, &times_s[t], 1);
        tick_data[t] = malloc(tick_size * sizeof(double));
        read_f64(in, tick_data[t], tick_size);
    }
    fclose(in);

    DAQPWorkspace work = {0};
    allocate_daqp_settings(&work);
    daqp_default_settings(work.settings);
    work.settings->rho_soft = 1e-8;
    work.settings->cycle_tol = 100;
    DAQPProblem qp = {0};
    qp.n = n; qp.m = m; qp.ms = 0; qp.H = NULL; qp.f = NULL;
    qp.A = A; qp.bupper = bu; qp.blower = bl; qp.sense = sense;
    qp.break_points = break_points; qp.nh = levels; qp.problem_type = 0;

    DAQPResult result;
    result.x = malloc(n * sizeof(double));
    result.lam = malloc(m * sizeof(double));

    for(int t = 0; t < ticks; t++){
        /* The tick's rows in DAQP's layout. */
        const double *p = tick_data[t];
        int row = 0;
        for(int k = 0; k < levels; k++){
            const int me = equalities[k], mi = inequalities[k];
            const double *Ae = p; p += (size_t)me * n;
            const double *b = p; p += me;
            const double *C = p; p += (size_t)mi * n;
            const double *l = p; p += mi;
            const double *u = p; p += mi;
            for(int r = 0; r < me; r++, row++){
                memcpy(A + (size_t)row * n, Ae + (size_t)r * n, n * sizeof(double));
                int zero = 1;
                for(int c = 0; c < n; c++) if(Ae[(size_t)r * n + c] != 0) { zero = 0; break; }
                if(zero){ bu[row] = DAQP_INF; bl[row] = -DAQP_INF; cold[row] = 0; }
                else { bu[row] = b[r]; bl[row] = b[r]; cold[row] = DAQP_ACTIVE + DAQP_IMMUTABLE; }
            }
            for(int r = 0; r < mi; r++, row++){
                memcpy(A + (size_t)row * n, C + (size_t)r * n, n * sizeof(double));
                bu[row] = bound(u[r]); bl[row] = bound(l[r]); cold[row] = 0;
            }
            break_points[k] = row;
        }
        memcpy(sense, cold, m * sizeof(int));
        double start = now_us();
        int flag;
        if(t == 0){
            flag = setup_daqp(&qp, &work, NULL);
            if(flag < 0){ fprintf(stderr, "setup failed: %d\n", flag); return 1; }
            for(int i = 0; i < m; i++) rho[i] = 1e-8;
            daqp_set_soft_weights(&work, rho, rho, NULL, NULL);
            start = now_us();
        }
        flag = daqp_update_ldp(DAQP_UPDATE_M + DAQP_UPDATE_d + DAQP_UPDATE_sense, &work, &qp);
        if(flag >= 0){
            daqp_solve(&result, &work);
            flag = result.exitflag;
        }
        times[t] = now_us() - start;
        flags[t] = flag;
        memcpy(solutions + (size_t)t * n, result.x, n * sizeof(double));
    }
    (void)scratch;

    char path[4096];
    snprintf(path, sizeof path, "%s.times", argv[2]);
    FILE *out = fopen(path, "a");
    for(int t = 0; t < ticks; t++) fprintf(out, t ? " %.3f" : "%.3f", times[t]);
    fprintf(out, "\n");
    fclose(out);
    snprintf(path, sizeof path, "%s.x", argv[2]);
    out = fopen(path, "wb");
    fwrite(solutions, sizeof(double), (size_t)ticks * n, out);
    fclose(out);
    int failed = 0;
    for(int t = 0; t < ticks; t++) if(flags[t] < 0) failed++;
    fprintf(stderr, "%s: %d ticks, %d with a negative exit flag\n", argv[1], ticks, failed);
    return 0;
}
