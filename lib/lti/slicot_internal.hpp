#pragma once
// Prototypes of the SLICOT 5.0 routines ffr calls (Debian libslicot-dev), gfortran ABI: all
// arguments by reference, INTEGER = int, one hidden CHARACTER length (size_t, gfortran >= 8) per
// character argument after the last regular argument. Argument lists checked against the
// routines' documentation headers; LDWORK minima are noted where each is called. Not public:
// use the typed wrappers in state_space.hpp, gramians.hpp, minimal_realization.hpp,
// balanced_truncation.hpp and hinf_norm.hpp.
#include <complex>
#include <cstddef>
#include <string>

namespace ffr::lti::internal {

using flen = std::size_t;

extern "C" {
void tb01pd_(const char* job, const char* equil, const int* n, const int* m, const int* p,
             double* a, const int* lda, double* b, const int* ldb, double* c, const int* ldc,
             int* nr, const double* tol, int* iwork, double* dwork, const int* ldwork, int* info,
             flen, flen);

void ab09ad_(const char* dico, const char* job, const char* equil, const char* ordsel, const int* n,
             const int* m, const int* p, int* nr, double* a, const int* lda, double* b,
             const int* ldb, double* c, const int* ldc, double* hsv, const double* tol, int* iwork,
             double* dwork, const int* ldwork, int* iwarn, int* info, flen, flen, flen, flen);

double ab13ad_(const char* dico, const char* equil, const int* n, const int* m, const int* p,
               const double* alpha, double* a, const int* lda, double* b, const int* ldb, double* c,
               const int* ldc, int* ns, double* hsv, double* dwork, const int* ldwork, int* info,
               flen, flen);

void ab13dd_(const char* dico, const char* jobe, const char* equil, const char* jobd, const int* n,
             const int* m, const int* p, double* fpeak, const double* a, const int* lda,
             const double* e, const int* lde, const double* b, const int* ldb, const double* c,
             const int* ldc, const double* d, const int* ldd, double* gpeak, const double* tol,
             int* iwork, double* dwork, const int* ldwork, std::complex<double>* cwork,
             const int* lcwork, int* info, flen, flen, flen, flen);

void sb02od_(const char* dico, const char* jobb, const char* fact, const char* uplo,
             const char* jobl, const char* sort, const int* n, const int* m, const int* p,
             const double* a, const int* lda, const double* b, const int* ldb, double* q,
             const int* ldq, double* r, const int* ldr, double* l, const int* ldl, double* rcond,
             double* x, const int* ldx, double* alfar, double* alfai, double* beta, double* s,
             const int* lds, double* t, const int* ldt, double* u, const int* ldu,
             const double* tol, int* iwork, double* dwork, const int* ldwork, int* bwork, int* info,
             flen, flen, flen, flen, flen, flen);

void sb03md_(const char* dico, const char* job, const char* fact, const char* trana, const int* n,
             double* a, const int* lda, double* u, const int* ldu, double* c, const int* ldc,
             double* scale, double* sep, double* ferr, double* wr, double* wi, int* iwork,
             double* dwork, const int* ldwork, int* info, flen, flen, flen, flen);
}

/// Throws NumericalError("SLICOT <routine> failed: <what>") for info != 0, with the name of an
/// illegal argument for info < 0 (recorded by ffr's XERBLA, which returns instead of stopping).
void check_info(const char* routine, int info, const std::string& meaning);

}  // namespace ffr::lti::internal
