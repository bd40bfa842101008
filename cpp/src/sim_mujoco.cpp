// MuJoCo's errors and warnings in the simulator's loop; see sim_mujoco.hpp and sim.hpp.
#include "sim_mujoco.hpp"

#include <cstdio>

#include "armweight/sim.hpp"

namespace armweight::sim {

// --- MuJoCo's errors and warnings ------------------------------------------------------------
//
// How MuJoCo reports (4.0.1): mju_error and mju_warning build an mjLogMessage and give it to
// the active log handler: the calling thread's own when one is set (_mjPRIVATE_setTlsLogHandler),
// else the process's (mju_setLogHandler). The process's default prints the message, appends it
// to MUJOCO_LOG.TXT, calls the legacy mju_user_error / mju_user_warning pointers when they are
// set, and after an error calls exit(): an error handler must not return. mj_warning counts
// every warning in mjData.warning[kind].number and prints only the first of each kind.
//
// What the loop does: for the length of run() it sets a thread-local handler, as MuJoCo's own
// Python bindings do around each call into MuJoCo (python/mujoco/errors.h), and restores the
// previous one before run() returns.
// - An error: the handler copies MuJoCo's message and the simulated time into the loop and
//   longjmps back to run(), which ends the stretch; the caller reads mujoco_error().
// - Any other message (a warning): forwarded to the handler that would have had it without us
//   (the thread's previous one, else the process's), so printing and a user's
//   mujoco.set_mju_user_warning callback behave as before. The counts come from mjData.warning,
//   read after every MuJoCo step.
//
// Why thread-local, not the global mju_user_error or mju_setLogHandler: the study runs loops in
// worker threads (a native stretch releases the GIL) and processes. A process-wide handler that
// two threads swap at once races (MuJoCo's global is a plain pointer), and one restored by the
// wrong thread stays installed after its run has ended. A thread-local handler is seen only by
// MuJoCo calls on its own thread; it nests (Python's mujoco functions, called from a Python law
// inside the loop, set and restore their own handler around the call, and ours is back after);
// and it leaves the process's handler and the legacy pointers alone. Python's mujoco module
// sets no process-wide handler on import (its modules only set the thread-local one around each
// call): without this, an error inside the loop reached MuJoCo's default and exited the process.
//
// Why longjmp, not a C++ exception: MuJoCo's engine is C, and unwinding a C++ exception through
// its frames is undefined unless it was built to allow it (-fexceptions), which its own
// bindings do not assume: they longjmp from the handler to a setjmp before the call, and throw
// only there, in C++. We do the same. The jump skips MuJoCo's frames, our handler and
// run_periods(), which hold no object with a destructor (the C++ rule for longjmp); what run()
// reads after the jump is in the loop's members or was set before setjmp. MuJoCo leaves its
// own state in mjData (its stack marks) as it was at the error: run() runs nothing more until
// the caller resets the data and calls start(). In the normal case this costs one setjmp and
// two thread-local stores per stretch and seven integer reads per MuJoCo step; nothing is
// allocated or thrown.

static_assert(mjNWARNING == kMujocoWarnings, "MuJoCo's warning kinds changed");
static_assert(mjWARN_INERTIA == 0 && mjWARN_CONTACTFULL == 1 && mjWARN_CNSTRFULL == 2 &&
                  mjWARN_BADQPOS == 3 && mjWARN_BADQVEL == 4 && mjWARN_BADQACC == 5 &&
                  mjWARN_BADCTRL == 6,
              "MuJoCo's warning kinds changed order");

const char *mujoco_warning_name(int kind) noexcept {
  static const char *const names[kMujocoWarnings] = {
      "mjWARN_INERTIA", "mjWARN_CONTACTFULL", "mjWARN_CNSTRFULL", "mjWARN_BADQPOS",
      "mjWARN_BADQVEL", "mjWARN_BADQACC",     "mjWARN_BADCTRL"};
  return kind >= 0 && kind < kMujocoWarnings ? names[kind] : "";
}

namespace detail {

thread_local Trap *active_trap = nullptr;

namespace {

// "func: subject" on one line: MuJoCo's line breaks and their indentation become "; ".
void one_line(const mjLogMessage *msg, char *out, std::size_t size) noexcept {
  char text[kMujocoMessage];
  if (msg->func != nullptr) {
    std::snprintf(text, sizeof text, "%s: %s", msg->func, msg->subject);
  } else {
    std::snprintf(text, sizeof text, "%s", msg->subject);
  }
  std::size_t at = 0;
  for (const char *c = text; *c != '\0' && at + 3 < size; ++c) {
    if (*c == '\n' || *c == '\r') {
      while (c[1] == ' ' || c[1] == '\t' || c[1] == '\n' || c[1] == '\r') ++c;
      if (c[1] == '\0') break;
      out[at++] = ';';
      out[at++] = ' ';
    } else {
      out[at++] = *c;
    }
  }
  out[at] = '\0';
}

}  // namespace

void on_mujoco_message(const mjLogMessage *msg) {
  Trap *trap = active_trap;
  if (trap == nullptr || msg->level != mjLOG_ERROR) {
    const mjfLogHandler next = trap != nullptr && trap->forward != nullptr
                                   ? trap->forward
                                   : _mjPRIVATE_getGlobalLogHandler();
    if (next != nullptr && next != &on_mujoco_message) next(msg);
    return;
  }
  one_line(msg, trap->message, trap->size);
  *trap->time = trap->data->time;
  std::longjmp(trap->jump, 1);
}

}  // namespace detail

}  // namespace armweight::sim
