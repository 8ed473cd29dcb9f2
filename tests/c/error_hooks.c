// MuJoCo's error handler shared between a host and stepstack: after
// stepstack_new has put its own hook in, an error of the host's own MuJoCo
// call still reaches the handler the host set, or, with none ("default"),
// MuJoCo's default behaviour: the message printed, exit(1).
// Usage: error_hooks MODEL.xml ROBOT.toml handler|default
#include <stdio.h>
#include <string.h>
#include "stepstack.h"

static int host_errors = 0;
static void host_error(const char *message) { host_errors++; printf("host handler: %s\n", message); }

int main(int argc, char **argv) {
  if (argc < 4) return 2;
  if (strcmp(argv[3], "handler") == 0) mju_user_error = host_error;
  char error[1024];
  mjModel *m = mj_loadXML(argv[1], NULL, error, sizeof error);
  StepstackController *c = m ? stepstack_new(m, argv[2], NULL, error, sizeof error) : NULL;
  if (!c) { fprintf(stderr, "%s\n", error); return 2; }
  mju_error("an error of the host's own");
  mjData *d = mj_makeData(m);
  mj_resetDataKeyframe(m, d, mj_name2id(m, mjOBJ_KEY, "half_sitting"));
  mj_step1(m, d);
  int code = stepstack_compute(c, m, d);
  printf("host errors: %d, compute after it: %d\n", host_errors, code);
  stepstack_free(c);
  mj_deleteData(d);
  mj_deleteModel(m);
  return host_errors == 1 && code == STEPSTACK_OK ? 0 : 1;
}
