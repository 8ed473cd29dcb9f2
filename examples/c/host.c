// A MuJoCo 2.2 host of stepstack: load the model, make the controller,
// install it in mjcb_control and let plain mj_step run it. It stands 3 s,
// reaches for a ball 1.1 m ahead of the right hand (a step is needed),
// then is uninstalled and, with zero torques, falls.
// Usage: host MODEL.xml ROBOT.toml [TICKS]  (TICKS: only that many steps)
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "stepstack.h"

// Steps until `until` seconds; returns the lowest pelvis height seen, m.
static double run(const mjModel *m, mjData *d, double until) {
  double lowest = d->qpos[2];
  while (d->time < until) { mj_step(m, d); lowest = fmin(lowest, d->qpos[2]); }
  return lowest;
}

int main(int argc, char **argv) {
  char error[1024];
  if (argc < 3) { fprintf(stderr, "usage: %s MODEL.xml ROBOT.toml [TICKS]\n", argv[0]); return 2; }
  mjModel *m = mj_loadXML(argv[1], NULL, error, sizeof error);
  if (!m) { fprintf(stderr, "%s\n", error); return 2; }
  mjData *d = mj_makeData(m);
  mj_resetDataKeyframe(m, d, mj_name2id(m, mjOBJ_KEY, "half_sitting"));
  StepstackController *c = stepstack_new(m, argv[2], NULL, error, sizeof error);
  if (!c) { fprintf(stderr, "stepstack_new: %s\n", error); return 2; }
  stepstack_install(c);
  StepstackBalance b;
  int ok = 1;
  if (argc > 3) {
    for (int i = atoi(argv[3]); i > 0; i--) mj_step(m, d);
  } else {
    double stood = run(m, d, 3.0);
    const double *hand = d->site_xpos + 3 * mj_name2id(m, mjOBJ_SITE, "r_hand");
    double ball[3] = {hand[0] + 1.1, -0.25, 1.0};
    stepstack_set_hand_target(c, "right", ball);
    double reached = run(m, d, 8.0);
    double miss = sqrt(pow(hand[0] - ball[0], 2) + pow(hand[1] - ball[1], 2) + pow(hand[2] - ball[2], 2));
    stepstack_balance(c, &b);
    printf("stood: 3.0 s, lowest pelvis %.3f m\n", stood);
    printf("reached: %llu step(s), hand %.1f mm from the ball, lowest pelvis %.3f m, fallback ticks %llu\n",
           (unsigned long long)b.steps, 1e3 * miss, reached, (unsigned long long)b.fallback_count);
    stepstack_uninstall();
    mju_zero(d->ctrl, m->nu);
    run(m, d, 11.0);
    printf("uninstalled: pelvis at %.3f m after 3 s at zero torque\n", d->qpos[2]);
    ok = stood > 0.6 && reached > 0.4 && miss < 0.02 && b.steps >= 1 && d->qpos[2] < 0.4;
  }
  stepstack_balance(c, &b);
  printf("ticks: %llu, last code %d (%s)\n", (unsigned long long)b.ticks, b.last_code, stepstack_last_error(c));
  stepstack_free(c);
  mj_deleteData(d);
  mj_deleteModel(m);
  return ok ? 0 : 1;
}
