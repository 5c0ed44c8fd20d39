/* Minimal test checks: each failing check prints where and why and marks the
 * test failed; the test's main returns check_exit(). Physics checks state the
 * measured value, the expected one and the tolerance. */
#ifndef GRANARY_TEST_CHECK_H
#define GRANARY_TEST_CHECK_H

#include <math.h>
#include <stdio.h>

static int check_failures = 0;
static int check_count = 0;

#define CHECK(cond, ...)                                                                           \
    do {                                                                                           \
        check_count++;                                                                             \
        if (!(cond)) {                                                                             \
            check_failures++;                                                                      \
            fprintf(stderr, "%s:%d: FAILED: %s: ", __FILE__, __LINE__, #cond);                     \
            fprintf(stderr, __VA_ARGS__);                                                          \
            fputc('\n', stderr);                                                                   \
        }                                                                                          \
    } while (0)

/* |measured - expected| <= tol * |expected| */
#define CHECK_REL(measured, expected, tol, what)                                                   \
    do {                                                                                           \
        double m_ = (measured), e_ = (expected), t_ = (tol);                                       \
        double r_ = fabs(m_ - e_) / fabs(e_);                                                      \
        check_count++;                                                                             \
        printf("  %-48s measured %.6g expected %.6g rel.err %.3g (tol %.3g)\n", what, m_, e_, r_,  \
               t_);                                                                                \
        if (!(r_ <= t_)) {                                                                         \
            check_failures++;                                                                      \
            fprintf(stderr,                                                                        \
                    "%s:%d: FAILED: %s: measured %.9g expected %.9g rel.err %.3g > "               \
                    "%.3g\n",                                                                      \
                    __FILE__, __LINE__, what, m_, e_, r_, t_);                                     \
        }                                                                                          \
    } while (0)

/* |measured - expected| <= tol */
#define CHECK_ABS(measured, expected, tol, what)                                                   \
    do {                                                                                           \
        double m_ = (measured), e_ = (expected), t_ = (tol);                                       \
        check_count++;                                                                             \
        printf("  %-48s measured %.6g expected %.6g abs.err %.3g (tol %.3g)\n", what, m_, e_,      \
               fabs(m_ - e_), t_);                                                                 \
        if (!(fabs(m_ - e_) <= t_)) {                                                              \
            check_failures++;                                                                      \
            fprintf(stderr, "%s:%d: FAILED: %s: measured %.9g expected %.9g > %.3g\n", __FILE__,   \
                    __LINE__, what, m_, e_, t_);                                                   \
        }                                                                                          \
    } while (0)

static inline int check_exit(void)
{
    printf("%d checks, %d failed\n", check_count, check_failures);
    return check_failures ? 1 : 0;
}

#endif
