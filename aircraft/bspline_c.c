/* Cubic tensor-product B-splines for CasADi: value, Jacobian and second derivatives, compiled.
 *
 * Built and loaded by aircraft/bspline_c.py. A table is registered once (its knots and
 * coefficients are copied here) and gets an id; CasADi calls the external functions
 *
 *     cdbs_n<N>d<D>m<M>(x, id) -> y        x: D x N points, y: M x N values
 *     jac_cdbs_n<N>d<D>m<M>                the Jacobian (block diagonal: one M x D block a point)
 *     jac_jac_cdbs_n<N>d<D>m<M>            its Jacobian (the second derivatives, M x D x D a point)
 *
 * with the names, inputs and outputs CasADi's External expects of a function and its
 * Jacobians, for chunks of N = 1, 4, 8, 16, 32, 64, 128 and 256 points (SIZES: a sparsity is
 * fixed when CasADi loads a function, so each chunk size is a function of its own). The
 * coefficients are in casadi.bspline's layout (the output index fastest, then the basis
 * indices, the first dimension fastest), so a table here and its casadi.bspline are the same
 * piecewise polynomial; like casadi.bspline, a point outside the knots is 0.
 *
 * Why: casadi.bspline's derivatives are other B-splines evaluated point by point through
 * CasADi's virtual machine; here one call evaluates the basis functions and their derivatives
 * once per point and contracts them with the coefficients dimension by dimension. And IPOPT
 * evaluates the constraints, their Jacobian and the Hessian at the same iterate, each asking
 * for the tables at the same points: the chunks evaluated lately are kept per thread (`lookup`),
 * so a table's value, Jacobian and second derivatives are computed once per iterate.
 */
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#define casadi_int long long int
#define EXPORT __attribute__((visibility("default")))
#define DEG 3
#define MAXD 3
#define MAXM 8
#define N_SIZES 8
#define MAX_TABLES 4096

static const int SIZES[N_SIZES] = {1, 4, 8, 16, 32, 64, 128, 256};

typedef struct {
  int d, m;
  casadi_int nk[MAXD];
  double* knots[MAXD];
  double* coef;
  casadi_int stride[MAXD];   /* in doubles: the step of each basis index */
} Table;

/* never reallocated: a table registered is read while others register */
static Table* tables[MAX_TABLES];
static int n_tables = 0;

EXPORT int cdbs_n_sizes(void) { return N_SIZES; }
EXPORT int cdbs_size(int i) { return i >= 0 && i < N_SIZES ? SIZES[i] : 0; }
EXPORT int cdbs_max_outputs(void) { return MAXM; }

static int free_table(Table* t) {
  int i;
  for (i = 0; i < MAXD; ++i) free(t->knots[i]);
  free(t->coef);
  free(t);
  return -1;
}

/* copy a table in; its id, or -1 (bad sizes, no memory, registry full) */
EXPORT int cdbs_register(int d, int m, const long long* nk, const double* k0, const double* k1,
                         const double* k2, const double* coef) {
  const double* ks[MAXD] = {k0, k1, k2};
  casadi_int n_coef = m;
  Table* t;
  int i;
  if (d < 1 || d > MAXD || m < 1 || m > MAXM || n_tables >= MAX_TABLES) return -1;
  for (i = 0; i < d; ++i) if (nk[i] < 2 * (DEG + 1)) return -1;
  t = calloc(1, sizeof(Table));
  if (!t) return -1;
  t->d = d; t->m = m;
  for (i = 0; i < d; ++i) {
    t->nk[i] = nk[i];
    t->knots[i] = malloc(sizeof(double) * nk[i]);
    if (!t->knots[i]) return free_table(t);
    memcpy(t->knots[i], ks[i], sizeof(double) * nk[i]);
    t->stride[i] = n_coef;
    n_coef *= nk[i] - DEG - 1;
  }
  t->coef = malloc(sizeof(double) * n_coef);
  if (!t->coef) return free_table(t);
  memcpy(t->coef, coef, sizeof(double) * n_coef);
  tables[n_tables] = t;
  return n_tables++;
}

/* The basis functions N_{span-DEG..span} and their first and second derivatives at x
   (Piegl & Tiller, The NURBS Book, A2.3). */
static void basis_ders(const double* U, casadi_int span, double x, double ders[3][DEG + 1]) {
  double ndu[DEG + 1][DEG + 1], left[DEG + 1], right[DEG + 1], a[2][DEG + 1];
  int j, r, k;
  ndu[0][0] = 1.0;
  for (j = 1; j <= DEG; ++j) {
    double saved = 0.0;
    left[j] = x - U[span + 1 - j];
    right[j] = U[span + j] - x;
    for (r = 0; r < j; ++r) {
      double tmp;
      ndu[j][r] = right[r + 1] + left[j - r];
      tmp = ndu[r][j - 1] / ndu[j][r];
      ndu[r][j] = saved + right[r + 1] * tmp;
      saved = left[j - r] * tmp;
    }
    ndu[j][j] = saved;
  }
  for (j = 0; j <= DEG; ++j) ders[0][j] = ndu[j][DEG];
  for (r = 0; r <= DEG; ++r) {
    int s1 = 0, s2 = 1;
    a[0][0] = 1.0;
    for (k = 1; k <= 2; ++k) {
      double dd = 0.0;
      int rk = r - k, pk = DEG - k, j1, j2;
      if (r >= k) {
        a[s2][0] = a[s1][0] / ndu[pk + 1][rk];
        dd = a[s2][0] * ndu[rk][pk];
      }
      j1 = (rk >= -1) ? 1 : -rk;
      j2 = (r - 1 <= pk) ? k - 1 : DEG - r;
      for (j = j1; j <= j2; ++j) {
        a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][rk + j];
        dd += a[s2][j] * ndu[rk + j][pk];
      }
      if (r <= pk) {
        a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
        dd += a[s2][k] * ndu[r][pk];
      }
      ders[k][r] = dd;
      j = s1; s1 = s2; s2 = j;
    }
  }
  for (j = 0; j <= DEG; ++j) {
    ders[1][j] *= DEG;
    ders[2][j] *= DEG * (DEG - 1);
  }
}

/* The knot span of x (U[span] <= x < U[span + 1], the last span closed); 0 outside the knots. */
static int find_span(const double* U, casadi_int nk, double x, casadi_int* span) {
  casadi_int lo = DEG, hi = nk - DEG - 1;
  if (!(x >= U[0] && x <= U[nk - 1])) return 0;
  if (x >= U[hi]) {
    *span = hi - 1;
    return 1;
  }
  while (hi - lo > 1) {
    casadi_int mid = (lo + hi) / 2;
    if (x < U[mid]) hi = mid; else lo = mid;
  }
  *span = lo;
  return 1;
}

/* One point: the derivatives of total order <= `order` of every output, contracted dimension
   by dimension: t[r0][r1][r2][o] = d^(r0+r1+r2) y_o / dx0^r0 dx1^r1 dx2^r2. False outside. */
static int point_derivatives(const Table* t, const double* x, int order, double out[3][3][3][MAXM]) {
  double B[MAXD][3][DEG + 1];
  double t1[3][DEG + 1][DEG + 1][MAXM], t2[3][3][DEG + 1][MAXM];
  casadi_int span[MAXD], base = 0;
  int d = t->d, m = t->m, k, a, b, c, o, r0, r1, r2;
  int nb = d > 1 ? DEG + 1 : 1, nc = d > 2 ? DEG + 1 : 1;
  int n1 = d > 1 ? order + 1 : 1, n2 = d > 2 ? order + 1 : 1;
  for (k = 0; k < d; ++k) {
    if (!find_span(t->knots[k], t->nk[k], x[k], &span[k])) return 0;
    basis_ders(t->knots[k], span[k], x[k], B[k]);
    base += (span[k] - DEG) * t->stride[k];
  }
  for (c = 0; c < nc; ++c) for (b = 0; b < nb; ++b) {
    const double* cf = t->coef + base + (d > 1 ? b * t->stride[1] : 0) + (d > 2 ? c * t->stride[2] : 0);
    for (r0 = 0; r0 <= order; ++r0) {
      double* s = t1[r0][b][c];
      for (o = 0; o < m; ++o) s[o] = 0.0;
      for (a = 0; a <= DEG; ++a) {
        double w = B[0][r0][a];
        const double* q = cf + a * t->stride[0];
        for (o = 0; o < m; ++o) s[o] += w * q[o];
      }
    }
  }
  for (r0 = 0; r0 <= order; ++r0) for (r1 = 0; r1 < n1 && r0 + r1 <= order; ++r1) for (c = 0; c < nc; ++c) {
    double* s = t2[r0][r1][c];
    for (o = 0; o < m; ++o) s[o] = 0.0;
    for (b = 0; b < nb; ++b) {
      double w = d > 1 ? B[1][r1][b] : 1.0;
      for (o = 0; o < m; ++o) s[o] += w * t1[r0][b][c][o];
    }
  }
  for (r0 = 0; r0 <= order; ++r0) for (r1 = 0; r1 < n1 && r0 + r1 <= order; ++r1)
    for (r2 = 0; r2 < n2 && r0 + r1 + r2 <= order; ++r2) {
      double* s = out[r0][r1][r2];
      for (o = 0; o < m; ++o) s[o] = 0.0;
      for (c = 0; c < nc; ++c) {
        double w = d > 2 ? B[2][r2][c] : 1.0;
        for (o = 0; o < m; ++o) s[o] += w * t2[r0][r1][c][o];
      }
    }
  return 1;
}

/* The n points' outputs of one order into `out` (layouts as `evaluate` gives them). */
static void fill(const Table* t, int n_pts, const double* x, int order, double* y, double* J, double* H) {
  double D[3][3][3][MAXM];
  int p, i, j, o, d = t->d, m = t->m;
  for (p = 0; p < n_pts; ++p) {
    if (!point_derivatives(t, x + d * p, order, D)) {
      memset(y + m * p, 0, sizeof(double) * m);
      if (order > 0) {
        memset(J + m * d * p, 0, sizeof(double) * m * d);
        memset(H + m * d * d * p, 0, sizeof(double) * m * d * d);
      }
      continue;
    }
    for (o = 0; o < m; ++o) y[m * p + o] = D[0][0][0][o];
    if (order == 0) continue;
    for (i = 0; i < d; ++i) {
      int e[3] = {0, 0, 0};
      e[i] = 1;
      for (o = 0; o < m; ++o) J[m * d * p + m * i + o] = D[e[0]][e[1]][e[2]][o];
    }
    for (j = 0; j < d; ++j) for (i = 0; i < d; ++i) {
      int e[3] = {0, 0, 0};
      e[i] += 1;
      e[j] += 1;
      for (o = 0; o < m; ++o) H[m * d * d * p + m * d * j + m * i + o] = D[e[0]][e[1]][e[2]][o];
    }
  }
}

/* Per thread, the chunks evaluated lately: CasADi asks for the value, the Jacobian (twice) and
   the second derivatives of a chunk at the same points within one Hessian evaluation, and an
   NLP's constraints, Jacobian and Hessian at the same iterate. A derivative request computes
   value, Jacobian and second derivatives together. Set-associative (a chunk's hash picks its
   set, the least recently used way of the set is replaced), so that every chunk of the largest
   NLPs (a 500 km averaging wave: ~7 table groups of 46 chunks of 32 points) stays while one
   iterate is evaluated, and a lookup reads one set, not every entry. A hit returns what a fresh
   evaluation would: the numbers do not depend on the cache. */
#define N_SETS 128
#define N_WAYS 8
typedef struct {
  int id, n_pts, order;           /* order 0: values only; 2: all three */
  unsigned long stamp;
  size_t cap;                      /* doubles allocated in buf */
  double* buf;                     /* x, then y, J, H */
} Entry;
static __thread Entry* entries;
static __thread unsigned long now;

static unsigned long long chunk_hash(int id, int n_pts, const double* x, size_t nx) {
  unsigned long long h = 1469598103934665603ULL ^ (unsigned long long)id ^ ((unsigned long long)n_pts << 32);
  size_t i;
  for (i = 0; i < nx; ++i) {
    unsigned long long u;
    memcpy(&u, x + i, sizeof u);
    h = (h ^ u) * 1099511628211ULL;
  }
  return h ^ (h >> 29);
}

static Entry* lookup(int id, int n_pts, int d, int m, const double* x, int order, double** y, double** J, double** H) {
  int k, victim = -1;
  size_t nx = (size_t)d * n_pts, ny = (size_t)m * n_pts, nJ = ny * d, nH = nJ * d, need = nx + ny + nJ + nH;
  Entry *set, *e;
  if (!entries) {
    entries = calloc((size_t)N_SETS * N_WAYS, sizeof(Entry));
    if (!entries) return 0;
  }
  ++now;
  set = entries + (chunk_hash(id, n_pts, x, nx) % N_SETS) * N_WAYS;
  for (k = 0; k < N_WAYS; ++k) {
    e = &set[k];
    if (e->buf && e->id == id && e->n_pts == n_pts && !memcmp(e->buf, x, sizeof(double) * nx)) {
      if (e->order >= order) {
        e->stamp = now;
        *y = e->buf + nx; *J = *y + ny; *H = *J + nJ;
        return e;
      }
      victim = k;     /* the same points at a lower order: refilled in place */
      break;
    }
  }
  if (victim < 0) {
    victim = 0;
    for (k = 1; k < N_WAYS; ++k) if (set[k].stamp < set[victim].stamp) victim = k;
  }
  e = &set[victim];
  if (e->cap < need) {
    double* b = realloc(e->buf, sizeof(double) * need);
    if (!b) return 0;
    e->buf = b;
    e->cap = need;
  }
  e->id = id; e->n_pts = n_pts; e->order = order > 0 ? 2 : 0; e->stamp = now;
  memcpy(e->buf, x, sizeof(double) * nx);
  *y = e->buf + nx; *J = *y + ny; *H = *J + nJ;
  fill(tables[id], n_pts, x, e->order, *y, *J, *H);
  return e;
}

/* n points of table `id` into `res`: order 0 the values (m a point), 1 the Jacobian's
   nonzeros (column k of point p: the m outputs), 2 the second derivatives' nonzeros (column j
   of point p: for each k, the m outputs). 1 if `id` is not a table of this d and m, or memory
   runs out. */
static int evaluate(int n_pts, int d, int m, const double* x, const double* id, int order, double* res) {
  int n = id ? (int)id[0] : -1;
  double *y, *J, *H;
  if (n < 0 || n >= n_tables || (double)n != id[0]) return 1;
  if (tables[n]->d != d || tables[n]->m != m) return 1;
  if (!res) return 0;
  if (!lookup(n, n_pts, d, m, x, order, &y, &J, &H)) return 1;
  memcpy(res, order == 0 ? y : (order == 1 ? J : H), sizeof(double) * m * n_pts * (order == 0 ? 1 : (order == 1 ? d : d * d)));
  return 0;
}

/* -- sparsity patterns (CasADi's compressed column format: nrow, ncol, colind, row) ---------- */
typedef struct {
  casadi_int *x, *id, *y, *empty_y, *jac, *empty_col, *empty_jac, *hess, *empty_h1, *empty_hy;
  casadi_int *empty_i_x, *empty_i_1, *empty_i_y;
} Patterns;

static Patterns patterns[N_SIZES][MAXD + 1][MAXM + 1];
/* CasADi asks for sparsities when it loads a function or builds a derivative, which threads
   (a Dask worker's) may do at once: the patterns are made under this lock */
static pthread_mutex_t patterns_lock = PTHREAD_MUTEX_INITIALIZER;

static casadi_int* dense(casadi_int nr, casadi_int nc) {
  casadi_int j, *s = malloc(sizeof(casadi_int) * (3 + nc + nr * nc));
  s[0] = nr; s[1] = nc;
  for (j = 0; j <= nc; ++j) s[2 + j] = j * nr;
  for (j = 0; j < nr * nc; ++j) s[3 + nc + j] = j % nr;
  return s;
}

static casadi_int* empty(casadi_int nr, casadi_int nc) {
  casadi_int j, *s = malloc(sizeof(casadi_int) * (3 + nc));
  s[0] = nr; s[1] = nc;
  for (j = 0; j <= nc; ++j) s[2 + j] = 0;
  return s;
}

static void make_patterns(Patterns* P, int size_index, int d, int m) {
  casadi_int n = SIZES[size_index], mn = m * n, dn = d * n, c, k, o, z;
  P->id = dense(1, 1);
  P->y = dense(m, n);
  P->empty_y = empty(m, n);
  /* the Jacobian (mn x dn): column k + d p holds the rows o + m p */
  P->jac = malloc(sizeof(casadi_int) * (3 + dn + m * dn));
  P->jac[0] = mn; P->jac[1] = dn;
  for (c = 0; c <= dn; ++c) P->jac[2 + c] = c * m;
  for (c = 0; c < dn; ++c) for (o = 0; o < m; ++o) P->jac[3 + dn + c * m + o] = o + m * (c / d);
  P->empty_col = empty(mn, 1);
  P->empty_jac = empty(mn, dn);
  /* the Jacobian of the Jacobian's entries (row r + mn c of entry (r, c)) by x: column j + d p
     holds the rows (o + m p) + mn (k + d p), k then o */
  P->hess = malloc(sizeof(casadi_int) * (3 + dn + m * d * dn));
  P->hess[0] = mn * dn; P->hess[1] = dn;
  z = 0;
  for (c = 0; c < dn; ++c) {
    casadi_int p = c / d;
    P->hess[2 + c] = z;
    for (k = 0; k < d; ++k) for (o = 0; o < m; ++o) P->hess[3 + dn + z++] = (o + m * p) + mn * (k + d * p);
  }
  P->hess[2 + dn] = z;
  P->empty_h1 = empty(mn * dn, 1);
  P->empty_hy = empty(mn * dn, mn);
  P->empty_i_x = empty(mn, dn);
  P->empty_i_1 = empty(mn, 1);
  P->empty_i_y = empty(mn, mn);
  P->x = dense(d, n);   /* last: the flag that the patterns are made */
}

static const Patterns* sp(int size_index, int d, int m) {
  Patterns* P = &patterns[size_index][d][m];
  pthread_mutex_lock(&patterns_lock);
  if (!P->x) make_patterns(P, size_index, d, m);
  pthread_mutex_unlock(&patterns_lock);
  return P;
}

#define VARIANT(I, N, D, M) \
EXPORT casadi_int cdbs_n##N##d##D##m##M##_n_in(void) { return 2; } \
EXPORT casadi_int cdbs_n##N##d##D##m##M##_n_out(void) { return 1; } \
EXPORT const casadi_int* cdbs_n##N##d##D##m##M##_sparsity_in(casadi_int i) { \
  const Patterns* P = sp(I, D, M); return i == 0 ? P->x : (i == 1 ? P->id : 0); } \
EXPORT const casadi_int* cdbs_n##N##d##D##m##M##_sparsity_out(casadi_int i) { return i == 0 ? sp(I, D, M)->y : 0; } \
EXPORT int cdbs_n##N##d##D##m##M(const double** arg, double** res, casadi_int* iw, double* w, int mem) { \
  return evaluate(N, D, M, arg[0], arg[1], 0, res[0]); } \
EXPORT casadi_int jac_cdbs_n##N##d##D##m##M##_n_in(void) { return 3; } \
EXPORT casadi_int jac_cdbs_n##N##d##D##m##M##_n_out(void) { return 2; } \
EXPORT const casadi_int* jac_cdbs_n##N##d##D##m##M##_sparsity_in(casadi_int i) { \
  const Patterns* P = sp(I, D, M); return i == 0 ? P->x : (i == 1 ? P->id : (i == 2 ? P->empty_y : 0)); } \
EXPORT const casadi_int* jac_cdbs_n##N##d##D##m##M##_sparsity_out(casadi_int i) { \
  const Patterns* P = sp(I, D, M); return i == 0 ? P->jac : (i == 1 ? P->empty_col : 0); } \
EXPORT int jac_cdbs_n##N##d##D##m##M(const double** arg, double** res, casadi_int* iw, double* w, int mem) { \
  return evaluate(N, D, M, arg[0], arg[1], 1, res[0]); } \
EXPORT casadi_int jac_jac_cdbs_n##N##d##D##m##M##_n_in(void) { return 5; } \
EXPORT casadi_int jac_jac_cdbs_n##N##d##D##m##M##_n_out(void) { return 6; } \
EXPORT const casadi_int* jac_jac_cdbs_n##N##d##D##m##M##_sparsity_in(casadi_int i) { \
  const Patterns* P = sp(I, D, M); \
  switch (i) { case 0: return P->x; case 1: return P->id; case 2: return P->empty_y; \
               case 3: return P->empty_jac; case 4: return P->empty_col; default: return 0; } } \
EXPORT const casadi_int* jac_jac_cdbs_n##N##d##D##m##M##_sparsity_out(casadi_int i) { \
  const Patterns* P = sp(I, D, M); \
  switch (i) { case 0: return P->hess; case 1: return P->empty_h1; case 2: return P->empty_hy; \
               case 3: return P->empty_i_x; case 4: return P->empty_i_1; case 5: return P->empty_i_y; \
               default: return 0; } } \
EXPORT int jac_jac_cdbs_n##N##d##D##m##M(const double** arg, double** res, casadi_int* iw, double* w, int mem) { \
  return evaluate(N, D, M, arg[0], arg[1], 2, res[0]); }

#define OUTPUTS(I, N, D) VARIANT(I, N, D, 1) VARIANT(I, N, D, 2) VARIANT(I, N, D, 3) VARIANT(I, N, D, 4) \
                         VARIANT(I, N, D, 5) VARIANT(I, N, D, 6) VARIANT(I, N, D, 7) VARIANT(I, N, D, 8)
#define DIMS(I, N) OUTPUTS(I, N, 1) OUTPUTS(I, N, 2) OUTPUTS(I, N, 3)
DIMS(0, 1)
DIMS(1, 4)
DIMS(2, 8)
DIMS(3, 16)
DIMS(4, 32)
DIMS(5, 64)
DIMS(6, 128)
DIMS(7, 256)
