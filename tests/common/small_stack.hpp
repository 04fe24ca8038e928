// Runs a function on a thread with a small stack (pthread_attr_setstacksize, 256 KB by default, as
// engines give their worker threads) and measures how much of it the function used: the free part
// of the stack is painted before the call and the deepest byte overwritten is found after it. A
// stack overflow (a fault on the guard page) is reported by name on standard error before the
// process exits, so the test that overflowed is named rather than dying silently.
#pragma once

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>

namespace comocap::testing {

// Under AddressSanitizer every frame carries redzones (several times the stack of the plain build),
// so the instrumented build (make sanitize) runs the same steps on 4 x 256 KB; the 256 KB figure is
// the uninstrumented build's.
#if defined(__SANITIZE_ADDRESS__)
#define COMOCAP_SMALL_STACK_SCALE 4
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define COMOCAP_SMALL_STACK_SCALE 4
#endif
#endif
#ifndef COMOCAP_SMALL_STACK_SCALE
#define COMOCAP_SMALL_STACK_SCALE 1
#endif
inline constexpr size_t kSmallStack = 256 * 1024 * COMOCAP_SMALL_STACK_SCALE;

struct StackUse {
  bool ran = false;
  size_t used = 0;  // bytes below the thread's entry frame that the function wrote
  size_t size = 0;  // the usable stack the thread had
};

namespace small_stack_detail {

constexpr unsigned char kPaint = 0xA5;
constexpr size_t kMargin = 2048;  // left unpainted below the painting frame

struct Job {
  std::function<void()> fn;
  const char* what = "";
  StackUse use;
};

// The step running on the small stack, for the overflow message (one small-stack thread at a time).
inline const char*& current_step() {
  static const char* step = "";
  return step;
}

inline void on_fault(int sig, siginfo_t*, void*) {
  const char* head = "small stack: stack overflow (or another fault) while running: ";
  const char* step = current_step();
  ssize_t ignored = ::write(2, head, std::strlen(head));
  ignored = ::write(2, step, std::strlen(step));
  ignored = ::write(2, "\n", 1);
  (void)ignored;
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

// Both walk stack memory below the live frames, which the sanitizer's bookkeeping may mark.
__attribute__((noinline, no_sanitize_address)) inline void paint(unsigned char* from, unsigned char* to) {
  for (volatile unsigned char* p = from; p < to; ++p) *p = kPaint;
}
__attribute__((noinline, no_sanitize_address)) inline const unsigned char* deepest_written(const unsigned char* from,
                                                                                        const unsigned char* to) {
  const volatile unsigned char* p = from;
  while (p < to && *p == kPaint) ++p;
  return const_cast<const unsigned char*>(p);
}

inline void* entry(void* arg) {
  Job& job = *static_cast<Job*>(arg);
  // The overflow handler runs on its own stack: the thread's is what overflowed.
  static unsigned char alt[64 * 1024];
  stack_t ss{};
  ss.ss_sp = alt;
  ss.ss_size = sizeof alt;
  stack_t previous{};
  ::sigaltstack(&ss, &previous);
  struct sigaction sa{};
  sa.sa_sigaction = on_fault;
  sa.sa_flags = SA_SIGINFO | SA_ONSTACK;
  ::sigaction(SIGSEGV, &sa, nullptr);
  ::sigaction(SIGBUS, &sa, nullptr);

  pthread_attr_t attr;
  void* base = nullptr;
  size_t size = 0;
  pthread_getattr_np(pthread_self(), &attr);
  pthread_attr_getstack(&attr, &base, &size);
  pthread_attr_destroy(&attr);
  auto* lo = static_cast<unsigned char*>(base);
  auto* top = static_cast<unsigned char*>(__builtin_frame_address(0));
  paint(lo, top - kMargin);
  current_step() = job.what;
  job.fn();
  current_step() = "";
  const unsigned char* deepest = deepest_written(lo, top - kMargin);
  job.use.ran = true;
  job.use.used = static_cast<size_t>(top - deepest);
  job.use.size = static_cast<size_t>(top - lo);
  // Give the thread back its own alternate stack: a sanitizer runtime releases the current one
  // when the thread ends, and this one is static.
  ::sigaltstack(&previous, nullptr);
  return nullptr;
}

}  // namespace small_stack_detail

// Runs fn to completion on a new thread whose stack is `bytes` (joined before returning).
inline StackUse run_on_small_stack(const char* what, std::function<void()> fn, size_t bytes = kSmallStack) {
  small_stack_detail::Job job;
  job.fn = std::move(fn);
  job.what = what;
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstacksize(&attr, bytes);
  pthread_t thread;
  if (pthread_create(&thread, &attr, small_stack_detail::entry, &job) == 0) pthread_join(thread, nullptr);
  pthread_attr_destroy(&attr);
  std::printf("[ stack    ] %-60s %6.1f KB of %6.1f KB\n", what, job.use.used / 1024.0, job.use.size / 1024.0);
  return job.use;
}

}  // namespace comocap::testing
