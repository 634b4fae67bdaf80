// Linked into every executable of the ThreadSanitizer build (ECOMPASS_SANITIZE=thread) only.
//
// Why: libstdc++ 12 implements std::timed_mutex::try_lock_until(steady_clock) with
// pthread_mutex_clocklock(CLOCK_MONOTONIC), which ThreadSanitizer's runtime does not intercept
// (LLVM 14's, and still 16's and 19's, from Debian 12: they intercept pthread_mutex_timedlock
// only). A lock taken that way is invisible to TSan, so its unlock is reported as "unlock of an
// unlocked mutex" and everything the lock orders as a race: Fast DDS takes its participant's
// send mutex so (RTPSParticipantImpl::sendSync), in every process. This definition, exported by
// the executable, takes precedence over glibc's for every library and locks through
// pthread_mutex_timedlock, which TSan sees. The monotonic deadline becomes a realtime one: only
// a wall-clock step while a thread waits would change how long it waits, not what it locks.
// The same for pthread_rwlock_clock{rd,wr}lock (std::shared_timed_mutex).
#define _GNU_SOURCE
#include <errno.h>
#include <pthread.h>
#include <time.h>

static int realtime_deadline(clockid_t clock, const struct timespec* abstime,
                             struct timespec* out) {
  if (clock == CLOCK_REALTIME) {
    *out = *abstime;
    return 0;
  }
  if (clock != CLOCK_MONOTONIC) return EINVAL;
  struct timespec mono, real;
  clock_gettime(CLOCK_MONOTONIC, &mono);
  clock_gettime(CLOCK_REALTIME, &real);
  long long left_ns =
      (long long)(abstime->tv_sec - mono.tv_sec) * 1000000000LL + (abstime->tv_nsec - mono.tv_nsec);
  if (left_ns < 0) left_ns = 0;
  long long ns = real.tv_nsec + left_ns % 1000000000LL;
  out->tv_sec = real.tv_sec + (time_t)(left_ns / 1000000000LL) + (time_t)(ns / 1000000000LL);
  out->tv_nsec = (long)(ns % 1000000000LL);
  return 0;
}

int pthread_mutex_clocklock(pthread_mutex_t* mutex, clockid_t clock,
                            const struct timespec* abstime) {
  struct timespec deadline;
  const int rc = realtime_deadline(clock, abstime, &deadline);
  return rc != 0 ? rc : pthread_mutex_timedlock(mutex, &deadline);
}

int pthread_rwlock_clockrdlock(pthread_rwlock_t* lock, clockid_t clock,
                               const struct timespec* abstime) {
  struct timespec deadline;
  const int rc = realtime_deadline(clock, abstime, &deadline);
  return rc != 0 ? rc : pthread_rwlock_timedrdlock(lock, &deadline);
}

int pthread_rwlock_clockwrlock(pthread_rwlock_t* lock, clockid_t clock,
                               const struct timespec* abstime) {
  struct timespec deadline;
  const int rc = realtime_deadline(clock, abstime, &deadline);
  return rc != 0 ? rc : pthread_rwlock_timedwrlock(lock, &deadline);
}
