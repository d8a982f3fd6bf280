/* The FMI 2.0 logger callback (fmi2CallbackLogger) is a printf-style C
 * variadic function. Stable Rust cannot define one, so this trampoline
 * formats the message with vsnprintf and hands the finished text to Rust
 * (spherebot_master_log_message in src/ffi.rs). It never dereferences a null
 * pointer: a null format is passed on as NULL, the other strings are passed
 * through for Rust to check. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

extern void spherebot_master_log_message(void *env, const char *instance, int status, const char *category,
                                         const char *text, size_t len);

void spherebot_master_logger(void *env, const char *instance, int status, const char *category,
                             const char *format, ...) {
  char small[512];
  va_list args;
  int n;
  if (format == NULL) {
    spherebot_master_log_message(env, instance, status, category, NULL, 0);
    return;
  }
  va_start(args, format);
  n = vsnprintf(small, sizeof small, format, args);
  va_end(args);
  if (n < 0) {
    /* An encoding error: no text (Rust reports it as unformattable). */
    spherebot_master_log_message(env, instance, status, category, NULL, 0);
    return;
  }
  if ((size_t)n < sizeof small) {
    spherebot_master_log_message(env, instance, status, category, small, (size_t)n);
    return;
  }
  {
    char *big = malloc((size_t)n + 1);
    if (big == NULL) {
      /* Out of memory: deliver the truncated text. */
      spherebot_master_log_message(env, instance, status, category, small, sizeof small - 1);
      return;
    }
    va_start(args, format);
    n = vsnprintf(big, (size_t)n + 1, format, args);
    va_end(args);
    spherebot_master_log_message(env, instance, status, category, big, n < 0 ? 0 : (size_t)n);
    free(big);
  }
}
