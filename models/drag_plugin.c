// icsi_pipette.drag: the fluid drag of a chain whose drag is proportional to its mass, as a MuJoCo
// passive-force plugin (sim/plugin.py builds and loads it; docs/MUJOCO.md section 3).
//
//   qfrc_passive -= kappa (M qvel - sum_excluded m_b qvel_b)
//
// M qvel is the joint-space momentum of every body; each excluded body (a root body on slide joints
// only, e.g. the holder) has its own momentum m_b qvel_b removed, so only the segments feel the drag.
// With segment mass m = h and inertia h^3/12 this is exactly the inertia-box drag the pipette model
// is calibrated to (force kappa m v_com, torque kappa I omega), in O(nnz(M)) from the factorised M
// instead of one Jacobian per body.
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#define MAX_EXCLUDED 8

typedef struct {
  mjtNum kappa;
  int nexcl;
  int dof[MAX_EXCLUDED];
  mjtNum mass[MAX_EXCLUDED];
} Drag;

static const char* kAttributes[] = {"kappa", "exclude"};

static int drag_nstate(const mjModel* m, int instance) { return 0; }

static int drag_init(const mjModel* m, mjData* d, int instance) {
  const char* kappa = mj_getPluginConfig(m, instance, "kappa");
  const char* exclude = mj_getPluginConfig(m, instance, "exclude");
  char* end = NULL;
  Drag* g = (Drag*)calloc(1, sizeof(Drag));
  if (!g || !kappa) {
    free(g);
    mju_warning("icsi_pipette.drag: config 'kappa' is missing");
    return -1;
  }
  g->kappa = strtod(kappa, &end);
  if (end == kappa || !(g->kappa >= 0)) {
    free(g);
    mju_warning("icsi_pipette.drag: config 'kappa' must be a number >= 0");
    return -1;
  }
  char names[512] = {0};
  if (exclude) strncpy(names, exclude, sizeof(names) - 1);
  for (char* name = strtok(names, " "); name; name = strtok(NULL, " ")) {
    int b = mj_name2id(m, mjOBJ_BODY, name);
    if (b < 0 || m->body_parentid[b] != 0) {
      free(g);
      mju_warning("icsi_pipette.drag: 'exclude' names a body that is not a root body");
      return -1;
    }
    for (int j = 0; j < m->body_dofnum[b]; j++) {
      int dof = m->body_dofadr[b] + j;
      if (m->jnt_type[m->dof_jntid[dof]] != mjJNT_SLIDE || g->nexcl == MAX_EXCLUDED) {
        free(g);
        mju_warning("icsi_pipette.drag: an excluded body may have slide joints only (at most 8)");
        return -1;
      }
      g->dof[g->nexcl] = dof;
      g->mass[g->nexcl++] = m->body_mass[b];
    }
  }
  d->plugin_data[instance] = (uintptr_t)g;
  return 0;
}

static void drag_destroy(mjData* d, int instance) {
  free((void*)d->plugin_data[instance]);
  d->plugin_data[instance] = 0;
}

static void drag_copy(mjData* dest, const mjModel* m, const mjData* src, int instance) {
  Drag* g = (Drag*)malloc(sizeof(Drag));
  if (!g) mju_error("icsi_pipette.drag: out of memory copying the plugin data");  // never a drag-free copy
  memcpy(g, (const void*)src->plugin_data[instance], sizeof(Drag));
  dest->plugin_data[instance] = (uintptr_t)g;
}

static void drag_reset(const mjModel* m, mjtNum* state, void* data, int instance) {}

static void drag_compute(const mjModel* m, mjData* d, int instance, int capability) {
  const Drag* g = (const Drag*)d->plugin_data[instance];
  if (!g || g->kappa == 0) return;
  mj_markStack(d);
  mjtNum* p = mj_stackAllocNum(d, m->nv);
  mj_mulM(m, d, p, d->qvel);
  for (int i = 0; i < g->nexcl; i++) p[g->dof[i]] -= g->mass[i] * d->qvel[g->dof[i]];
  mju_addToScl(d->qfrc_passive, p, -g->kappa, m->nv);
  mj_freeStack(d);
}

mjPLUGIN_LIB_INIT(icsi_pipette_drag) {
  mjpPlugin plugin;
  mjp_defaultPlugin(&plugin);
  plugin.name = "icsi_pipette.drag";
  plugin.capabilityflags = mjPLUGIN_PASSIVE;
  plugin.nattribute = sizeof(kAttributes) / sizeof(kAttributes[0]);
  plugin.attributes = kAttributes;
  plugin.nstate = drag_nstate;
  plugin.init = drag_init;
  plugin.destroy = drag_destroy;
  plugin.copy = drag_copy;
  plugin.reset = drag_reset;
  plugin.compute = drag_compute;
  mjp_registerPlugin(&plugin);
}
