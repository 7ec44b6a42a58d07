/* dfq_check.h: the shared main() of the Check unit tests. Each test file defines
 * dfq_test_suite(); dfq_check.c runs it and turns failures into the exit status. */
#ifndef DFQ_CHECK_H
#define DFQ_CHECK_H

#include <check.h>

Suite *dfq_test_suite(void);

#endif
