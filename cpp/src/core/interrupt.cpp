// Rate-limited interrupt polling with a sticky flag (core/interrupt.hpp).
#include "myoscale/core/interrupt.hpp"

#include <atomic>
#include <chrono>
#include <thread>

#include "myoscale/core/errors.hpp"

namespace myoscale {

namespace {

constexpr auto kPollInterval = std::chrono::milliseconds(200);

std::atomic<InterruptHook> g_hook{nullptr};
std::atomic<bool> g_requested{false};
std::thread::id g_hook_thread;
thread_local std::chrono::steady_clock::time_point t_last_poll{};

}  // namespace

void set_interrupt_hook(InterruptHook hook) {
    g_hook_thread = std::this_thread::get_id();
    g_hook.store(hook);
}

bool interrupt_requested() {
    if (g_requested.load(std::memory_order_relaxed)) return true;
    InterruptHook hook = g_hook.load(std::memory_order_relaxed);
    if (!hook || std::this_thread::get_id() != g_hook_thread) return false;
    const auto now = std::chrono::steady_clock::now();
    if (now - t_last_poll < kPollInterval) return false;
    t_last_poll = now;
    if (hook()) g_requested.store(true);
    return g_requested.load();
}

void check_interrupt(const std::string& where) {
    if (interrupt_requested()) throw Interrupted("interrupted during " + where);
}

void clear_interrupt() { g_requested.store(false); }

void request_interrupt() { g_requested.store(true); }

}  // namespace myoscale
