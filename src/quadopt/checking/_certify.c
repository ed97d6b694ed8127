/* The checker's proof loop, compiled: quadopt.checking._enclosure.certify step for step.
 *
 * No physics here. The rows at points come from the compiled point kernel (quadopt_rows_K of
 * quadopt.physics._kernel) and the enclosures from the compiled interval kernel (quadopt_enclose),
 * both generated from quadopt.physics.dynamics, passed in as function pointers. The path and the yaw
 * are trigonometric series given as matrices built by quadopt.trajectories.fourier: the derivatives
 * of orders lo..hi at t are [cos(k W t) | sin(k W t)] @ M. What this file adds is the bookkeeping of
 * _enclosure.certify (cells, Taylor lower bounds, Newton points, the ladder of cuts, bisection) in
 * one C call instead of a hundred numpy calls: the algorithm, its closing rule and so its proof are
 * the Python function's (docs/proof.md); tests/test_certify_compiled.py holds the two to the same
 * verdicts and bounds.
 */
#pragma STDC FP_CONTRACT OFF
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize ("fp-contract=off")
#endif
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef int (*rows_fn)(long, long, long, const double*, const double*, const double*,
                       const double*, double*);
typedef int (*enc_fn)(long, const double*, const double*, const double*, double*);

/* Everything one piece's proof needs (mirrored by quadopt.checking._compiled_proof._Problem). */
typedef struct {
  void* rows;             /* quadopt_rows_4 of the vehicle's variant */
  void* enclose;          /* quadopt_enclose of the vehicle's variant */
  long n_rows;            /* R: rows of the point kernel (bounds and the two monitors) */
  long lag;               /* the command rows 10..17 need f_i clear of 0 */
  long root_min_pos;      /* sqrt(f_min) > 0: the lower command rows need it too */
  /* the path: derivatives of orders 0..top as basis @ path_m, basis = [cos(r t) | sin(r t)] */
  long nh;
  const double* rates;    /* (nh,) k W */
  const double* path_m;   /* (2 nh, 3 (top + 1)) row-major */
  long path_cols;         /* 3 (top + 1) */
  /* the yaw: kind 0 = none (0 rad), 1 = constant yaw0, 2 = series */
  long yaw_kind;
  double yaw0;
  long ynh;
  const double* yrates;
  const double* yaw_m;    /* (2 ynh, ytop + 1) row-major; yaw0 added to order 0 */
  long yaw_cols;
  /* the point kernel: path orders p_lo..p_hi, yaw orders 0..p_yaw */
  long p_lo, p_hi, p_yaw;
  const double* params;   /* vehicle_params */
  const double* limits;   /* limit_params */
  /* the interval kernel: path orders e_lo..e_hi (centres), radii from the next order and the
     bounds; yaw orders 0..e_yaw (centres) */
  long e_lo, e_hi, e_yaw;
  const double* acc_bounds; /* (3 (e_hi - e_lo + 1),) bounds of orders e_lo + 2 .. e_hi + 2 */
  const double* yaw_bounds; /* (e_yaw + 1,) bounds of orders 2 .. e_yaw + 2, or NULL */
  const double* iparams;  /* interval_params */
  long n_guarded;         /* 2, or 6 with lag */
  long n_out;             /* the interval kernel's outputs (guarded + rows) */
  /* constants of quadopt.checking._enclosure */
  double cert_tol, valid_floor, radius_rtol;
  long max_levels, block, max_ladder;
} Problem;

/* np.minimum: NaN wins */
static inline double npmin(double a, double b) {
  if (a != a) return a;
  if (b != b) return b;
  return a < b ? a : b;
}

static inline double npmax(double a, double b) {
  if (a != a) return a;
  if (b != b) return b;
  return a > b ? a : b;
}

/* the derivative columns c0..c1-1 of a series at t, written to out[0..c1-c0-1] */
static void series(long nh, const double* rates, const double* m, long cols, long c0, long c1,
                   double t, double* basis, double* out) {
  for (long k = 0; k < nh; ++k) {
    double arg = t * rates[k];
    basis[k] = cos(arg);
    basis[nh + k] = sin(arg);
  }
  for (long c = c0; c < c1; ++c) out[c - c0] = 0.0;
  for (long j = 0; j < 2 * nh; ++j) {
    double b = basis[j];
    const double* row = m + j * cols;
    for (long c = c0; c < c1; ++c) out[c - c0] += b * row[c];
  }
}

/* the yaw's orders 0..top at t (out[0..top]) */
static void yaw_at(const Problem* P, double t, long top, double* basis, double* out) {
  for (long r = 0; r <= top; ++r) out[r] = 0.0;
  if (P->yaw_kind == 2 && P->ynh > 0) series(P->ynh, P->yrates, P->yaw_m, P->yaw_cols, 0, top + 1, t, basis, out);
  if (P->yaw_kind != 0) out[0] += P->yaw0;
}

typedef struct {
  const Problem* P;
  double* d;      /* scratch: path derivatives per sample */
  double* y;
  double* basis;
  long cap;       /* samples the scratch holds */
  double* best_v;
  double* best_t;
  long samples;
} Eval;

static int grow(double** p, long n) {
  double* q = (double*)realloc(*p, (size_t)(n > 0 ? n : 1) * sizeof(double));
  if (!q) return 1;
  *p = q;
  return 0;
}

/* rows and their two derivatives at n times: out (3, R, n) */
static int evaluate_only(Eval* E, long n, const double* times, double* out) {
  const Problem* P = E->P;
  long nd = 3 * (P->p_hi - P->p_lo + 1), ny = P->p_yaw + 1;
  if (n > E->cap) {
    if (grow(&E->d, n * nd) || grow(&E->y, n * ny)) return 1;
    E->cap = n;
  }
  for (long i = 0; i < n; ++i) {
    series(P->nh, P->rates, P->path_m, P->path_cols, 3 * P->p_lo, 3 * (P->p_hi + 1), times[i],
           E->basis, E->d + i * nd);
    yaw_at(P, times[i], P->p_yaw, E->basis, E->y + i * ny);
  }
  if (n && ((rows_fn)P->rows)(0, n, n, E->d, E->y, P->params, P->limits, out)) return 2;
  return 0;
}

/* the same, counted as samples, lowering best */
static int evaluate(Eval* E, long n, const double* times, double* out) {
  const long R = E->P->n_rows;
  int bad = evaluate_only(E, n, times, out);
  if (bad) return bad;
  E->samples += n;
  for (long r = 0; r < R; ++r) {  /* np.argmin: the first smallest (NaN first) */
    long j = -1;
    double v = 0;
    for (long i = 0; i < n; ++i) {
      double x = out[r * n + i];
      if (j < 0 || x < v || (x != x && v == v)) { v = x; j = i; if (x != x) break; }
    }
    if (j >= 0 && v < E->best_v[r]) { E->best_v[r] = v; E->best_t[r] = times[j]; }
  }
  return 0;
}

/* remainder bounds M (R, n) of cells [lo, hi] (remainder_bounds without an envelope) */
static int enclose(const Problem* P, long n, const double* lo, const double* hi, double* m,
                   long ldm, double* basis) {
  long k_lo = P->e_lo, k_hi = P->e_hi, ny = P->e_yaw + 1, R = P->n_rows;
  long half = 3 * (k_hi - k_lo + 1), nd = half + 3;  /* centres of orders e_lo..e_hi + 1 */
  long G = P->n_guarded, NO = P->n_out;
  double* d = (double*)malloc((size_t)(n * 2 * half + 1) * sizeof(double));
  double* y = (double*)malloc((size_t)(n * 2 * ny + 1) * sizeof(double));
  double* out = (double*)malloc((size_t)(n * 2 * NO + 1) * sizeof(double));
  double* c = (double*)malloc((size_t)(nd + ny + 2) * sizeof(double));
  if (!d || !y || !out || !c) { free(d); free(y); free(out); free(c); return 1; }
  for (long i = 0; i < n; ++i) {
    double mid = 0.5 * (lo[i] + hi[i]);
    double h = nextafter(fmax(hi[i] - mid, mid - lo[i]), INFINITY);
    series(P->nh, P->rates, P->path_m, P->path_cols, 3 * k_lo, 3 * (k_hi + 2), mid, basis, c);
    double* di = d + i * 2 * half;
    for (long j = 0; j < half; ++j) {
      di[j] = c[j];
      di[half + j] = (fabs(c[j + 3]) * h + P->acc_bounds[j] * (0.5 * h * h)) * (1.0 + P->radius_rtol);
    }
    double* yi = y + i * 2 * ny;
    if (P->yaw_bounds == NULL) {
      for (long j = 0; j < 2 * ny; ++j) yi[j] = 0.0;
    } else {
      double* yc = c + nd;
      yaw_at(P, mid, ny, basis, yc);  /* orders 0..e_yaw + 1 */
      for (long j = 0; j < ny; ++j) {
        yi[j] = yc[j];
        yi[ny + j] = (fabs(yc[j + 1]) * h + P->yaw_bounds[j] * (0.5 * h * h)) * (1.0 + P->radius_rtol);
      }
    }
  }
  int bad = n ? ((enc_fn)P->enclose)(n, d, y, P->iparams, out) : 0;
  for (long i = 0; i < n && !bad; ++i) {
    const double* elo = out + i * 2 * NO;
    const double* ehi = elo + NO;
    int valid = (elo[0] > P->valid_floor) && (elo[1] > P->valid_floor);
    for (long r = 0; r < R; ++r) {
      double a = elo[G + r], b = ehi[G + r];
      double v = npmax(fabs(a), fabs(b));
      if (!(isfinite(a) && isfinite(b) && a <= b)) v = INFINITY;
      m[r * ldm + i] = v;
    }
    if (P->lag) {
      for (long j = 0; j < 4; ++j) {
        if (!(elo[2 + j] > P->valid_floor)) {
          m[(10 + 2 * j) * ldm + i] = INFINITY;
          if (P->root_min_pos) m[(11 + 2 * j) * ldm + i] = INFINITY;
        }
      }
    }
    if (!valid) for (long r = 0; r < R; ++r) m[r * ldm + i] = INFINITY;
  }
  free(d); free(y); free(out); free(c);
  return bad ? 2 : 0;
}

static inline double quad_min(double p, double g, double c, double h) {
  double v = npmin(p, p + h * (g + (0.5 * h) * c));
  int inner = (c > 0) && (g < 0) && (-g < c * h);
  if (inner) v = npmin(v, p - (g * g) / (2.0 * c));
  return v;
}

/* the cell lower bound of one (row, cell) pair */
static inline double lower_of(double pa, double ga, double ca, double pb, double gb, double cb,
                              double m, double h) {
  double q = npmin(quad_min(pa, ga, ca, h), quad_min(pb, -gb, cb, h));
  return q - m * (h * h * h / 6.0);
}

static inline double clip(double x, double lo, double hi) {
  if (x != x) return x;
  return x < lo ? lo : (x > hi ? hi : x);
}

static double model_minimiser(double pa, double ga, double ca, double pb, double gb, double cb,
                              double ta, double tb) {
  double h = 0.5 * (tb - ta);
  double ua = clip(ca > 0 ? -ga / ca : (ga < 0 ? h : 0.0), 0.0, h);
  double ub = clip(cb > 0 ? gb / cb : (gb > 0 ? h : 0.0), 0.0, h);
  double qa = pa + ga * ua + 0.5 * ca * ua * ua;
  double qb = pb - gb * ub + 0.5 * cb * ub * ub;
  double pt = (qa <= qb) ? ta + ua : tb - ub;
  return (pt != pt) ? 0.5 * (ta + tb) : pt;
}

static double tolerance(const Problem* P, double best) {
  double b = (isfinite(best)) ? fabs(best) : 0.0;
  return P->cert_tol * (b > 1.0 ? b : 1.0);
}

/* cells: ends (6 arrays of R x cap, row r at r * cap), m, own, active */
typedef struct {
  long n, cap;
  double *ta, *tb, *e[6], *m;
  unsigned char *own, *active;
} Cells;

static void cells_free(Cells* C) {
  free(C->ta); free(C->tb); free(C->m); free(C->own); free(C->active);
  for (int i = 0; i < 6; ++i) free(C->e[i]);
  memset(C, 0, sizeof(*C));
}

static int cells_alloc(Cells* C, long R, long cap) {
  memset(C, 0, sizeof(*C));
  C->cap = cap > 0 ? cap : 1;
  C->ta = malloc(sizeof(double) * C->cap);
  C->tb = malloc(sizeof(double) * C->cap);
  C->m = malloc(sizeof(double) * R * C->cap);
  C->own = malloc(C->cap);
  C->active = malloc(R * C->cap);
  int bad = !C->ta || !C->tb || !C->m || !C->own || !C->active;
  for (int i = 0; i < 6; ++i) {
    C->e[i] = malloc(sizeof(double) * R * C->cap);
    bad |= !C->e[i];
  }
  if (bad) { cells_free(C); return 1; }
  return 0;
}

typedef struct { double t; long owner; } Cut;

static int cut_cmp(const void* a, const void* b) {
  const Cut* x = (const Cut*)a;
  const Cut* y = (const Cut*)b;
  if (x->owner != y->owner) return x->owner < y->owner ? -1 : 1;
  if (x->t < y->t) return -1;
  if (x->t > y->t) return 1;
  return 0;
}

static int dbl_cmp(const void* a, const void* b) {
  double x = *(const double*)a, y = *(const double*)b;
  return x < y ? -1 : (x > y ? 1 : 0);
}

/* Returns 1 when every cell of every row closed (resolved), 0 when not (budget, levels, floating
 * point), < 0 on failure (-1 memory, -2 a kernel). effort: samples, cells, newton, splits,
 * enclosures. best_v, best_t (R) come in as the grid's and leave lowered; lower (R) out. */
long quadopt_certify(const Problem* P, long n_t, const double* t, const double* sig, long budget,
                     const double* floors, double* best_v, double* best_t, double* lower,
                     long* effort) {
  const long R = P->n_rows;
  long status = 0;
  Eval E = {P, NULL, NULL, NULL, 0, best_v, best_t, n_t};
  long bsz = 2 * (P->nh > P->ynh ? P->nh : P->ynh) + 2;
  E.basis = malloc(sizeof(double) * bsz);
  Cells C, N;
  memset(&N, 0, sizeof(N));
  long n = n_t - 1;
  double *low = NULL, *h = NULL, *centres = NULL, *pts = NULL, *s = NULL, *tolr = NULL;
  long *owner = NULL;
  unsigned char *open_ = NULL;
  Cut* cuts = NULL;
  effort[0] = n_t; effort[1] = n; effort[2] = 0; effort[3] = 0; effort[4] = 0;
  if (!E.basis || cells_alloc(&C, R, n)) { free(E.basis); return -1; }
  C.n = n;
  for (long r = 0; r < R; ++r) {
    lower[r] = INFINITY;
    for (long c = 0; c < n; ++c) {
      C.e[0][r * C.cap + c] = sig[r * n_t + c];
      C.e[1][r * C.cap + c] = sig[(R + r) * n_t + c];
      C.e[2][r * C.cap + c] = sig[(2 * R + r) * n_t + c];
      C.e[3][r * C.cap + c] = sig[r * n_t + c + 1];
      C.e[4][r * C.cap + c] = sig[(R + r) * n_t + c + 1];
      C.e[5][r * C.cap + c] = sig[(2 * R + r) * n_t + c + 1];
      C.active[r * C.cap + c] = 1;
    }
  }
  for (long c = 0; c < n; ++c) { C.ta[c] = t[c]; C.tb[c] = t[c + 1]; C.own[c] = 0; }
  /* the first bounds: one enclosure per block of BLOCK cells, valid for each of its cells */
  {
    long nb = (n + P->block - 1) / P->block;
    double* blo = malloc(sizeof(double) * (nb + 1));
    double* bhi = malloc(sizeof(double) * (nb + 1));
    double* bm = malloc(sizeof(double) * R * (nb + 1));
    if (!blo || !bhi || !bm) { free(blo); free(bhi); free(bm); status = -1; goto done; }
    for (long b = 0; b < nb; ++b) {
      long s0 = b * P->block, s1 = s0 + P->block < n ? s0 + P->block : n;
      blo[b] = C.ta[s0];
      bhi[b] = C.tb[s1 - 1];
    }
    int bad = enclose(P, nb, blo, bhi, bm, nb, E.basis);
    if (!bad) {
      for (long b = 0; b < nb; ++b) {
        long s0 = b * P->block, s1 = s0 + P->block < n ? s0 + P->block : n;
        for (long r = 0; r < R; ++r)
          for (long c = s0; c < s1; ++c) C.m[r * C.cap + c] = bm[r * nb + b];
      }
    }
    free(blo); free(bhi); free(bm);
    effort[4] = nb;
    if (bad) { status = bad == 1 ? -1 : -2; goto done; }
  }
  tolr = malloc(sizeof(double) * (R + 1));
  if (!tolr) { status = -1; goto done; }

  for (long level = 0; level <= P->max_levels; ++level) {
    n = C.n;
    long cap = C.cap;
    free(low); free(h); free(open_);
    low = malloc(sizeof(double) * R * cap + 8);
    h = malloc(sizeof(double) * cap + 8);
    open_ = malloc(R * cap + 8);
    if (!low || !h || !open_) { status = -1; goto done; }
    for (long c = 0; c < n; ++c) h[c] = nextafter(0.5 * (C.tb[c] - C.ta[c]), INFINITY);
#define IDX(r, c) ((r) * cap + (c))
#define LOWER(r, c) lower_of(C.e[0][IDX(r, c)], C.e[1][IDX(r, c)], C.e[2][IDX(r, c)], \
                             C.e[3][IDX(r, c)], C.e[4][IDX(r, c)], C.e[5][IDX(r, c)], \
                             C.m[IDX(r, c)], h[c])
    for (long r = 0; r < R; ++r)
      for (long c = 0; c < n; ++c) low[IDX(r, c)] = LOWER(r, c);
#define OPENED() do { \
      for (long r = 0; r < R; ++r) { \
        double thr = best_v[r] - tolerance(P, best_v[r]); \
        int closed_row = isinf(floors[r]) && floors[r] < 0; \
        for (long c = 0; c < n; ++c) { \
          double lw = low[IDX(r, c)]; \
          open_[IDX(r, c)] = C.active[IDX(r, c)] && !((lw >= thr) || (lw >= floors[r]) || closed_row); \
        } \
      } } while (0)
    OPENED();
    /* redo: open cells whose bound is inherited or proved nothing */
    {
      long nr = 0;
      long* which = malloc(sizeof(long) * (n + 1));
      if (!which) { status = -1; goto done; }
      for (long c = 0; c < n; ++c) {
        int any = 0, fin = 1;
        for (long r = 0; r < R; ++r) { any |= open_[IDX(r, c)]; fin &= isfinite(C.m[IDX(r, c)]) != 0; }
        if (any && (!C.own[c] || !fin)) which[nr++] = c;
      }
      if (nr) {
        double* rlo = malloc(sizeof(double) * nr);
        double* rhi = malloc(sizeof(double) * nr);
        double* rm = malloc(sizeof(double) * R * nr);
        int bad = (!rlo || !rhi || !rm) ? 1 : 0;
        if (!bad) {
          for (long i = 0; i < nr; ++i) { rlo[i] = C.ta[which[i]]; rhi[i] = C.tb[which[i]]; }
          bad = enclose(P, nr, rlo, rhi, rm, nr, E.basis);
        }
        if (!bad) {
          effort[4] += nr;
          for (long i = 0; i < nr; ++i) {
            long c = which[i];
            C.own[c] = 1;
            for (long r = 0; r < R; ++r) {
              C.m[IDX(r, c)] = npmin(C.m[IDX(r, c)], rm[r * nr + i]);
              low[IDX(r, c)] = LOWER(r, c);
            }
          }
          OPENED();
        }
        free(rlo); free(rhi); free(rm);
        if (bad) { free(which); status = bad == 1 ? -1 : -2; goto done; }
      }
      free(which);
    }
    /* the Newton points of every open pair lower best first */
    long np = 0;
    free(centres); free(owner);
    centres = malloc(sizeof(double) * (R * n + 1));
    owner = malloc(sizeof(long) * (R * n + 1));
    if (!centres || !owner) { status = -1; goto done; }
    for (long r = 0; r < R; ++r)
      for (long c = 0; c < n; ++c)
        if (open_[IDX(r, c)]) {
          centres[np] = model_minimiser(C.e[0][IDX(r, c)], C.e[1][IDX(r, c)], C.e[2][IDX(r, c)],
                                        C.e[3][IDX(r, c)], C.e[4][IDX(r, c)], C.e[5][IDX(r, c)],
                                        C.ta[c], C.tb[c]);
          owner[np++] = c;
        }
    if (np) {
      long ni = 0;
      free(pts);
      pts = malloc(sizeof(double) * (np + 1));
      if (!pts) { status = -1; goto done; }
      for (long i = 0; i < np; ++i)
        if (centres[i] > C.ta[owner[i]] && centres[i] < C.tb[owner[i]]) pts[ni++] = centres[i];
      if (ni) {
        qsort(pts, ni, sizeof(double), dbl_cmp);
        long u = 0;
        for (long i = 0; i < ni; ++i) if (u == 0 || pts[i] != pts[u - 1]) pts[u++] = pts[i];
        effort[2] += u;
        free(s);
        s = malloc(sizeof(double) * 3 * R * u);
        if (!s) { status = -1; goto done; }
        int bad = evaluate(&E, u, pts, s);
        if (bad) { status = bad == 1 ? -1 : -2; goto done; }
        OPENED();
      }
    }
    long n_split = 0;
    for (long r = 0; r < R; ++r) {
      double lw = INFINITY;
      for (long c = 0; c < n; ++c)
        if (C.active[IDX(r, c)] && !open_[IDX(r, c)]) lw = npmin(lw, low[IDX(r, c)]);
      lower[r] = npmin(lower[r], lw);
    }
    long* renumber = malloc(sizeof(long) * (n + 1));
    if (!renumber) { status = -1; goto done; }
    for (long c = 0; c < n; ++c) {
      int any = 0;
      for (long r = 0; r < R; ++r) any |= open_[IDX(r, c)];
      renumber[c] = any ? n_split++ : -1;
    }
    if (n_split == 0) { free(renumber); status = 1; goto done; }
    /* keep the cells to split (in place: renumber[c] <= c), their open rows active */
    {
      long k = 0;
      for (long i = 0; i < np; ++i)
        if (renumber[owner[i]] >= 0) { centres[k] = centres[i]; owner[k++] = renumber[owner[i]]; }
      np = k;
      for (long c = 0; c < n; ++c) {
        long d = renumber[c];
        if (d < 0) continue;
        C.ta[d] = C.ta[c]; C.tb[d] = C.tb[c]; C.own[d] = C.own[c];
        for (long r = 0; r < R; ++r) {
          for (int e = 0; e < 6; ++e) C.e[e][IDX(r, d)] = C.e[e][IDX(r, c)];
          C.m[IDX(r, d)] = C.m[IDX(r, c)];
          C.active[IDX(r, d)] = open_[IDX(r, c)];
        }
      }
      C.n = n = n_split;
    }
    free(renumber);
    if (level == P->max_levels || E.samples > budget) break;
    /* the cuts: midpoints, and around each Newton point the ladder c +- delta 2^j */
    for (long r = 0; r < R; ++r) tolr[r] = tolerance(P, best_v[r]);
    long ncut_max = n, ncut = 0;
    for (long i = 0; i < np; ++i) ncut_max += 2 * (P->max_ladder + 1);
    free(cuts);
    cuts = malloc(sizeof(Cut) * (ncut_max + n + 1));
    if (!cuts) { status = -1; goto done; }
    for (long c = 0; c < n; ++c) { cuts[ncut].t = C.ta[c]; cuts[ncut++].owner = c; }  /* the starts */
    {
      double* ratio = malloc(sizeof(double) * (n + 1));
      if (!ratio) { status = -1; goto done; }
      for (long c = 0; c < n; ++c) {
        double q = 0.0;
        for (long r = 0; r < R; ++r) q = npmax(q, C.active[IDX(r, c)] ? C.m[IDX(r, c)] / tolr[r] : 0.0);
        ratio[c] = q;
      }
      for (long i = 0; i < np; ++i) {
        long o = owner[i];
        double width = C.tb[o] - C.ta[o];
        double delta = cbrt(3.0 / ratio[o]);
        if (!(delta > 0)) delta = width;
        double steps = ceil(log2(fmax(width / delta, 1.0)));
        if (steps > P->max_ladder) steps = (double)P->max_ladder;
        for (long j = 0; j <= P->max_ladder && j <= steps; ++j) {
          double off = delta * ldexp(1.0, (int)j);
          double a = centres[i] - off, b = centres[i] + off;
          if (a > C.ta[o] && a < C.tb[o]) { cuts[ncut].t = a; cuts[ncut++].owner = o; }
          if (b > C.ta[o] && b < C.tb[o]) { cuts[ncut].t = b; cuts[ncut++].owner = o; }
        }
      }
      for (long c = 0; c < n; ++c) {
        double mid = 0.5 * (C.ta[c] + C.tb[c]);
        if (mid > C.ta[c] && mid < C.tb[c]) { cuts[ncut].t = mid; cuts[ncut++].owner = c; }
      }
      free(ratio);
    }
    qsort(cuts, ncut, sizeof(Cut), cut_cmp);
    long u = 0;
    for (long i = 0; i < ncut; ++i)
      if (u == 0 || cuts[i].owner != cuts[u - 1].owner || cuts[i].t > cuts[u - 1].t) cuts[u++] = cuts[i];
    ncut = u;
    /* the new cells: first of an owner starts at its ta (sorted first: the cuts lie inside) */
    long n_new = ncut, n_pts = 0;
    free(pts);
    pts = malloc(sizeof(double) * (ncut + 1));
    if (!pts) { status = -1; goto done; }
    int fp_fail = 0;
    for (long i = 0; i < ncut; ++i) {
      int first = (i == 0) || cuts[i].owner != cuts[i - 1].owner;
      int tail = (i == ncut - 1) || cuts[i].owner != cuts[i + 1].owner;
      double stop = tail ? C.tb[cuts[i].owner] : cuts[i + 1].t;
      if (!(cuts[i].t < stop)) fp_fail = 1;
      if (!first) pts[n_pts++] = cuts[i].t;
    }
    if (fp_fail || n_pts == 0) break;  /* floating point cannot split these times */
    free(s);
    s = malloc(sizeof(double) * (3 * R * n_pts + 1));
    if (!s) { status = -1; goto done; }
    {
      int bad = evaluate(&E, n_pts, pts, s);
      if (bad) { status = bad == 1 ? -1 : -2; goto done; }
    }
    if (cells_alloc(&N, R, n_new)) { status = -1; goto done; }
    N.n = n_new;
    {
      long q = 0;  /* index into the new points */
      for (long i = 0; i < ncut; ++i) {
        long o = cuts[i].owner;
        int first = (i == 0) || cuts[i].owner != cuts[i - 1].owner;
        int tail = (i == ncut - 1) || cuts[i].owner != cuts[i + 1].owner;
        N.ta[i] = cuts[i].t;
        N.tb[i] = tail ? C.tb[o] : cuts[i + 1].t;
        N.own[i] = 0;
        for (long r = 0; r < R; ++r) {
          long ni = r * N.cap + i;
          if (first) {
            for (int e = 0; e < 3; ++e) N.e[e][ni] = C.e[e][IDX(r, o)];
          } else {
            for (int e = 0; e < 3; ++e) N.e[e][ni] = s[(e * R + r) * n_pts + q];
          }
          if (i > 0 && !first)  /* the previous piece of the same cell ends here */
            for (int e = 0; e < 3; ++e) N.e[3 + e][ni - 1] = N.e[e][ni];
          if (tail)
            for (int e = 0; e < 3; ++e) N.e[3 + e][ni] = C.e[3 + e][IDX(r, o)];
          N.m[ni] = C.m[IDX(r, o)];
          N.active[ni] = C.active[IDX(r, o)];
        }
        if (!first) ++q;
      }
    }
    effort[3] += n_new - n;
    effort[1] += n_new - n;
    cells_free(&C);
    C = N;
    memset(&N, 0, sizeof(N));
#undef OPENED
  }
  /* what is left open still bounds */
  {
    long cap = C.cap;
    n = C.n;
    for (long c = 0; c < n; ++c) h[c] = nextafter(0.5 * (C.tb[c] - C.ta[c]), INFINITY);
    for (long r = 0; r < R; ++r) {
      double lw = INFINITY;
      for (long c = 0; c < n; ++c)
        if (C.active[IDX(r, c)]) {
          double v = LOWER(r, c);
          lw = npmin(lw, v != v ? -INFINITY : v);
        }
      lower[r] = npmin(lower[r], lw);
    }
  }
  status = 0;
done:
  effort[0] = E.samples;
  cells_free(&C);
  cells_free(&N);
  free(E.d); free(E.y); free(E.basis);
  free(low); free(h); free(open_); free(centres); free(owner); free(pts); free(s); free(tolr); free(cuts);
  return status;
}

/* _newton._start: where the slope's cubic Hermite interpolant over [lo, hi] vanishes */
static double newton_start(double lo, double hi, double g0, double g1, double c0, double c1,
                           long steps) {
  double w = hi - lo;
  double a = w * c0, b = w * c1;
  double k2 = 3 * (g1 - g0) - 2 * a - b;
  double k3 = 2 * (g0 - g1) + a + b;
  double u = g0 / (g0 - g1);
  for (long i = 0; i < steps; ++i) {
    double h = g0 + u * (a + u * (k2 + u * k3));
    double dh = a + u * (2 * k2 + 3 * u * k3);
    u = clip(dh > 0 ? u - h / dh : u, 0.0, 1.0);
  }
  double tc = lo + u * w;
  return isfinite(tc) ? clip(tc, lo, hi) : 0.5 * (lo + hi);
}

/* _newton._absorb of the moving pairs: per row, the smallest value (the first of equals; a NaN
   among a row's values changes nothing for that row) lowers best */
static void absorb_pairs(long np, const long* row, const double* tm, const double* v, long R,
                         double* best_v, double* best_t, unsigned char* seen, double* pv, long* pi) {
  for (long r = 0; r < R; ++r) seen[r] = 0;
  for (long i = 0; i < np; ++i) {
    long r = row[i];
    double x = v[i];
    if (seen[r] == 2) continue;  /* a NaN: the row is left alone */
    if (x != x) { seen[r] = 2; continue; }
    if (!seen[r] || x < pv[r]) { pv[r] = x; pi[r] = i; seen[r] = 1; }
  }
  for (long r = 0; r < R; ++r)
    if (seen[r] == 1 && pv[r] < best_v[r]) { best_v[r] = pv[r]; best_t[r] = tm[pi[r]]; }
}

/* _newton.polish_rows: Newton on every (row, cell) pair of the given rows where the slope turns
 * from - to + on the grid t (n_t, with sig (3, R, n_t)). best_v, best_t lowered; returns the
 * (row, point) pairs evaluated (>= 0) or < 0 on failure. */
long quadopt_polish(const Problem* P, long n_t, const double* t, const double* sig, long n_rows_p,
                    const long* rows_p, double* best_v, double* best_t, double t0, double t1,
                    long iterations, double newton_tol, long start_steps) {
  const long R = P->n_rows;
  const double* d = sig + R * n_t;
  const double* c2 = sig + 2 * R * n_t;
  long npair = 0;
  for (long q = 0; q < n_rows_p; ++q)
    for (long c = 0; c + 1 < n_t; ++c)
      if (d[rows_p[q] * n_t + c] < 0 && d[rows_p[q] * n_t + c + 1] > 0) ++npair;
  if (npair == 0) return 0;
  long *row = malloc(sizeof(long) * npair), *cell = malloc(sizeof(long) * npair);
  long *idx = malloc(sizeof(long) * npair), *pi = malloc(sizeof(long) * (R + 1));
  long *rm = malloc(sizeof(long) * npair);
  double *tc = malloc(sizeof(double) * npair), *tm = malloc(sizeof(double) * npair);
  double *vals = malloc(sizeof(double) * npair), *s = malloc(sizeof(double) * 3 * R * npair);
  double *pv = malloc(sizeof(double) * (R + 1));
  unsigned char *moving = malloc(npair), *big = malloc(R + 1), *seen = malloc(R + 1);
  Eval E = {P, NULL, NULL, NULL, 0, best_v, best_t, 0};
  long bsz = 2 * (P->nh > P->ynh ? P->nh : P->ynh) + 2;
  E.basis = malloc(sizeof(double) * bsz);
  long effort = 0, status = 0;
  if (!row || !cell || !idx || !rm || !pi || !tc || !tm || !vals || !s || !pv || !moving || !big || !seen
      || !E.basis) { status = -1; goto out; }
  {
    long k = 0;
    for (long q = 0; q < n_rows_p; ++q)
      for (long c = 0; c + 1 < n_t; ++c) {
        long r = rows_p[q];
        if (d[r * n_t + c] < 0 && d[r * n_t + c + 1] > 0) {
          row[k] = r; cell[k] = c;
          tc[k] = newton_start(t[c], t[c + 1], d[r * n_t + c], d[r * n_t + c + 1], c2[r * n_t + c],
                               c2[r * n_t + c + 1], start_steps);
          moving[k++] = 1;
        }
      }
  }
  double tol = newton_tol * (t1 - t0);
  for (long it = 0; it <= iterations; ++it) {
    long m = 0;
    for (long i = 0; i < npair; ++i) if (moving[i]) { idx[m] = i; tm[m] = tc[i]; ++m; }
    if (m == 0) break;
    int bad = evaluate_only(&E, m, tm, s);
    if (bad) { status = bad == 1 ? -1 : -2; goto out; }
    for (long j = 0; j < m; ++j) rm[j] = row[idx[j]];
    for (long j = 0; j < m; ++j) vals[j] = s[rm[j] * m + j];
    absorb_pairs(m, rm, tm, vals, R, best_v, best_t, seen, pv, pi);
    if (it == iterations) break;  /* the last points are absorbed, not stepped */
    effort += m;
    for (long r = 0; r < R; ++r) big[r] = 0;
    for (long j = 0; j < m; ++j) {
      double g1 = s[(R + rm[j]) * m + j], g2 = s[(2 * R + rm[j]) * m + j];
      double step = g2 > 0 ? g1 / g2 : 0.0;
      vals[j] = step;
      if (!(fabs(step) <= tol)) big[rm[j]] = 1;  /* a NaN step keeps its row going */
    }
    long still = 0;
    for (long j = 0; j < m; ++j) {
      long i = idx[j];
      if (big[rm[j]]) tc[i] = clip(tm[j] - vals[j], t[cell[i]], t[cell[i] + 1]);
      moving[i] = big[rm[j]];
      still |= moving[i];
    }
    if (!still) break;
  }
out:
  free(row); free(cell); free(idx); free(rm); free(pi); free(tc); free(tm); free(vals); free(s); free(pv);
  free(moving); free(big); free(seen); free(E.d); free(E.y); free(E.basis);
  return status < 0 ? status : effort;
}

/* _grid._adaptive_grid's result: n samples, their times (sorted) and rows (3, R, n); freed by
   quadopt_free */
typedef struct {
  long n;
  double* t;
  double* sig;
} Grid;

void quadopt_free(Grid* g) {
  free(g->t);
  free(g->sig);
  g->t = g->sig = NULL;
  g->n = 0;
}

typedef struct { double t; long i; } Stamp;

static int stamp_cmp(const void* a, const void* b) {
  const Stamp* x = (const Stamp*)a;
  const Stamp* y = (const Stamp*)b;
  if (x->t < y->t) return -1;
  if (x->t > y->t) return 1;
  return x->i < y->i ? -1 : (x->i > y->i ? 1 : 0);  /* stable */
}

/* _grid._adaptive_grid: the base grid t (n_t times; with_mids: its midpoints are evaluated with it),
 * cells split where the cubic Hermite interpolant misses a row at the midpoint by more than
 * atol + rtol |value| (the lag's command rows of a rotor below f_min excepted), at most max_splits
 * times and max_samples samples. Returns 1 resolved, 0 not, < 0 on failure; out holds the samples. */
long quadopt_grid(const Problem* P, long n_t, const double* t, long with_mids, long max_samples,
                  long max_splits, double atol, double rtol, Grid* out) {
  const long R = P->n_rows;
  long cap = 2 * n_t + 16, n = 0, resolved = 1, status = 0;
  double* ts = malloc(sizeof(double) * cap);
  double* vs = malloc(sizeof(double) * 3 * R * cap);  /* sample-major: (n, 3, R) */
  long nc = n_t - 1;
  long* lo = malloc(sizeof(long) * (nc + 1));  /* cells as sample indices of their ends */
  long* hi = malloc(sizeof(long) * (nc + 1));
  long *nlo = NULL, *nhi = NULL;
  double *tm = NULL, *s = NULL;
  Eval E = {P, NULL, NULL, NULL, 0, NULL, NULL, 0};
  long bsz = 2 * (P->nh > P->ynh ? P->nh : P->ynh) + 2;
  E.basis = malloc(sizeof(double) * bsz);
  out->n = 0; out->t = NULL; out->sig = NULL;
  if (!ts || !vs || !lo || !hi || !E.basis) { status = -1; goto fail; }
#define PUSH(count, times, rowsbuf) do { \
    long need_ = n + (count); \
    if (need_ > cap) { \
      long nc_ = 2 * need_; \
      double* a_ = realloc(ts, sizeof(double) * nc_); \
      if (!a_) { status = -1; goto fail; } \
      ts = a_; \
      double* b_ = realloc(vs, sizeof(double) * 3 * R * nc_); \
      if (!b_) { status = -1; goto fail; } \
      vs = b_; cap = nc_; \
    } \
    for (long i_ = 0; i_ < (count); ++i_) { \
      ts[n + i_] = (times)[i_]; \
      for (long k_ = 0; k_ < 3; ++k_) \
        for (long r_ = 0; r_ < R; ++r_) \
          vs[(n + i_) * 3 * R + k_ * R + r_] = (rowsbuf)[(k_ * R + r_) * (count) + i_]; \
    } \
    n = need_; } while (0)
  /* the base grid and, with it, its midpoints (one evaluation) */
  long first_n = with_mids ? 2 * n_t - 1 : n_t;
  tm = malloc(sizeof(double) * (first_n + 1));
  s = malloc(sizeof(double) * 3 * R * (first_n + 1));
  if (!tm || !s) { status = -1; goto fail; }
  for (long i = 0; i < n_t; ++i) tm[i] = t[i];
  for (long i = 0; i + 1 < n_t && with_mids; ++i) tm[n_t + i] = 0.5 * (t[i] + t[i + 1]);
  {
    int bad = evaluate_only(&E, first_n, tm, s);
    if (bad) { status = bad == 1 ? -1 : -2; goto fail; }
  }
  PUSH(first_n, tm, s);  /* samples 0..n_t-1 the grid, then the midpoints */
  for (long c = 0; c < nc; ++c) { lo[c] = c; hi[c] = c + 1; }
  long total = n_t;
  long pending = with_mids;  /* the first midpoints are already evaluated */
  for (long split = 0; split <= max_splits; ++split) {
    if (split == max_splits || total + nc > max_samples) { resolved = 0; break; }
    total += nc;
    long base;  /* the sample index of the first midpoint of this level */
    if (split == 0 && pending) {
      base = n_t;
    } else {
      double* t2 = realloc(tm, sizeof(double) * (nc + 1));
      double* s2 = realloc(s, sizeof(double) * 3 * R * (nc + 1));
      if (!t2 || !s2) { if (t2) tm = t2; if (s2) s = s2; status = -1; goto fail; }
      tm = t2; s = s2;
      for (long c = 0; c < nc; ++c) tm[c] = 0.5 * (ts[lo[c]] + ts[hi[c]]);
      int bad = evaluate_only(&E, nc, tm, s);
      if (bad) { status = bad == 1 ? -1 : -2; goto fail; }
      base = n;
      PUSH(nc, tm, s);
    }
    free(nlo); free(nhi);
    nlo = malloc(sizeof(long) * (2 * nc + 1));
    nhi = malloc(sizeof(long) * (2 * nc + 1));
    if (!nlo || !nhi) { status = -1; goto fail; }
    long nb = 0;
    long* badc = malloc(sizeof(long) * (nc + 1));
    if (!badc) { status = -1; goto fail; }
    for (long c = 0; c < nc; ++c) {
      long m = base + c;
      double h = ts[hi[c]] - ts[lo[c]];
      const double* v0 = vs + lo[c] * 3 * R;
      const double* v1 = vs + hi[c] * 3 * R;
      const double* vm = vs + m * 3 * R;
      int skip[4] = {0, 0, 0, 0};
      if (P->lag)
        for (int j = 0; j < 4; ++j)
          skip[j] = (v0[3 + 2 * j] < 0) || (v1[3 + 2 * j] < 0) || (vm[3 + 2 * j] < 0);
      int miss = 0;
      for (long r = 0; r < R && !miss; ++r) {
        if (P->lag && r >= 10 && r < 18 && skip[(r - 10) / 2]) continue;
        double pred = 0.5 * (v0[r] + v1[r]) + (v0[R + r] - v1[R + r]) * (h / 8.0);
        double pm = vm[r];
        if (fabs(pred - pm) > atol + rtol * fabs(pm)) miss = 1;
      }
      if (miss) badc[nb++] = c;
    }
    if (nb == 0) { free(badc); break; }
    /* lo = [lo[bad], mid[bad]], hi = [mid[bad], hi[bad]] */
    for (long i = 0; i < nb; ++i) {
      long c = badc[i];
      nlo[i] = lo[c]; nhi[i] = base + c;
      nlo[nb + i] = base + c; nhi[nb + i] = hi[c];
    }
    free(badc);
    free(lo); free(hi);
    lo = nlo; hi = nhi; nlo = nhi = NULL;
    nc = 2 * nb;
  }
  /* every sample in time order (stable: the order of evaluation among equal times) */
  {
    Stamp* st = malloc(sizeof(Stamp) * (n + 1));
    out->t = malloc(sizeof(double) * (n + 1));
    out->sig = malloc(sizeof(double) * 3 * R * (n + 1));
    if (!st || !out->t || !out->sig) { free(st); status = -1; goto fail; }
    for (long i = 0; i < n; ++i) { st[i].t = ts[i]; st[i].i = i; }
    qsort(st, n, sizeof(Stamp), stamp_cmp);
    for (long j = 0; j < n; ++j) {
      long i = st[j].i;
      out->t[j] = ts[i];
      for (long k = 0; k < 3; ++k)
        for (long r = 0; r < R; ++r) out->sig[(k * R + r) * n + j] = vs[i * 3 * R + k * R + r];
    }
    free(st);
    out->n = n;
  }
#undef PUSH
  free(ts); free(vs); free(lo); free(hi); free(nlo); free(nhi); free(tm); free(s);
  free(E.d); free(E.y); free(E.basis);
  return resolved;
fail:
  free(ts); free(vs); free(lo); free(hi); free(nlo); free(nhi); free(tm); free(s);
  free(E.d); free(E.y); free(E.basis);
  quadopt_free(out);
  return status;
}
