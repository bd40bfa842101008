// MuJoCo's errors inside the loop: a thread-local log handler that longjmps back to
// Loop::run (the reasons are in sim_mujoco.cpp). Internal to the simulator's sources.
#ifndef ARMWEIGHT_SIM_MUJOCO_HPP
#define ARMWEIGHT_SIM_MUJOCO_HPP

#include <mujoco/mujoco.h>

#include <csetjmp>
#include <cstddef>

// MuJoCo's thread-local log handler. libmujoco exports these two for MuJoCo's own Python
// bindings (python/mujoco/private.h in its repository); its public headers do not declare them.
// MuJoCo is pinned to one version (a mismatch is refused when a plant is made), so a change to
// them fails the build, not a run.
extern "C" {
MJAPI mjfLogHandler _mjPRIVATE_setTlsLogHandler(mjfLogHandler handler);
MJAPI mjfLogHandler _mjPRIVATE_getGlobalLogHandler(void);
}

namespace armweight::sim::detail {

// Where a MuJoCo error inside run() goes: the jump back and the loop's members to fill.
struct Trap {
  std::jmp_buf jump;
  mjfLogHandler forward;  // the handler this thread would use without us (null: the process's)
  const mjData *data;
  char *message;
  std::size_t size;
  double *time;
};

// The trap of the run() in progress on this thread (null outside one).
extern thread_local Trap *active_trap;

// The handler run() installs: an error jumps to the active trap; anything else is forwarded.
void on_mujoco_message(const mjLogMessage *msg);

}  // namespace armweight::sim::detail

#endif  // ARMWEIGHT_SIM_MUJOCO_HPP
