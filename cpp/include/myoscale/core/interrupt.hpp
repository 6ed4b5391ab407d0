// Interrupts (Ctrl-C) in long C++ loops (issue #10: "every long loop polls").
//
// The core knows nothing of Python: the binding installs a hook that, with
// the GIL briefly reacquired, asks the interpreter whether a signal is
// pending (PyErr_CheckSignals). Loops call interrupt_requested() once per
// step or per block; it consults the hook at most every kPollInterval and
// only from the thread that installed it (signals are delivered to the main
// thread; other threads, OpenMP workers included, read the sticky flag).
// A loop that sees a request stops at a complete state and either returns
// what it has (flagged) or throws Interrupted via check_interrupt().
#pragma once

#include <string>

namespace myoscale {

/// Returns true if the user asked to stop; installed by the Python binding.
using InterruptHook = bool (*)();

/// Install the hook for the calling thread (nullptr removes it).
void set_interrupt_hook(InterruptHook hook);

/// Cheap, rate-limited poll (a clock read; the hook at most every ~200 ms).
/// Sticky: once true it stays true until clear_interrupt().
bool interrupt_requested();

/// Throw Interrupted("interrupted during <where>") if a request is pending.
void check_interrupt(const std::string& where);

/// Forget a pending request (the binding calls it after reporting one).
void clear_interrupt();

/// Set the sticky flag (tests; a signal handler of a C++ program).
void request_interrupt();

}  // namespace myoscale
