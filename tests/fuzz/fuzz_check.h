/* The fuzz harnesses' invariant check: a broken one is a finding (its line on stderr, then abort(), which
 * libFuzzer reports with the input). */
#ifndef FUZZ_CHECK_H
#define FUZZ_CHECK_H
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>

#define check(ok) check_at((ok) != 0, __FILE__, __LINE__)

static inline void check_at(bool ok, const char *file, int line)
{
    if (!ok) {
        (void)fprintf(stderr, "invariant broken: %s:%d\n", file, line);
        abort();
    }
}
#endif /* FUZZ_CHECK_H */
