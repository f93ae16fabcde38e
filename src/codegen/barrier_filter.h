/* The decentralised barrier filter (docs/theory.md §8), written once in C99 (also valid C++):
   `dcoupling export` copies this text into the header it emits (dck_ -> <prefix>_,
   DCK_ -> <PREFIX>_, DCK_SQRT -> sqrt or sqrtf), and the library compiles the same text in
   float and double, planar and spatial, to state and test what the header computes
   (codegen/barrier_filter_emulation.hpp). It expects dck_real, DCK_DIMENSION,
   DCK_SAFETY_NEIGHBOURS and DCK_SQRT to be defined; no include guard (included once per
   instantiation). Same rows, order and tolerances as control/barrier_filter.cpp.

   Each agent solves  min |u - u_nom|^2  s.t.  -2 e_j^T u <= (gamma / 2) h_j  (its k nearest
   others j, h_j = |e_j|^2 - D^2) and  -/+u_c <= gamma h_c  (the arena's walls), exactly, by
   active sets of at most DCK_DIMENSION rows. */

/* The filter's constants: the scenario's safety block (see the macros above it). */
typedef struct {
  dck_real distance;  /* D = 2 (radius + margin + braking margin): pairs are kept this far apart */
  dck_real gamma;     /* the linear class-K gain, 1/s; gamma dt <= 1 keeps h >= 0 per step */
  dck_real tolerance; /* a row is met within tolerance (1 + |b| + |a| |u|) */
  dck_real singular;  /* an active set whose Gram determinant is below this x its diagonal's product is skipped */
  int neighbours;     /* k <= DCK_SAFETY_NEIGHBOURS: the nearest others (as the agent knows them) */
  int walls;          /* 1: keep the disc inside lower .. upper */
  dck_real lower[DCK_DIMENSION], upper[DCK_DIMENSION];
} dck_barrier_config;

#define DCK_BARRIER_ROWS (DCK_SAFETY_NEIGHBOURS + 2 * DCK_DIMENSION)

static inline dck_real dck_barrier_dot(const dck_real* a, const dck_real* b) {
  dck_real s = a[0] * b[0];
  int r;
  for (r = 1; r < DCK_DIMENSION; ++r) s += a[r] * b[r];
  return s;
}

/* Finite: x - x is 0 for every finite x and NaN for inf and NaN. */
static inline int dck_barrier_finite(const dck_real* a) {
  int r;
  for (r = 0; r < DCK_DIMENSION; ++r)
    if (!(a[r] - a[r] == 0)) return 0;
  return 1;
}

/* Every row met at u within the tolerance of its scale. */
static inline int dck_barrier_feasible(int count, dck_real rows[][DCK_DIMENSION], const dck_real* bounds,
                                       const dck_real* u, dck_real tolerance) {
  const dck_real u_norm = DCK_SQRT(dck_barrier_dot(u, u));
  int l;
  for (l = 0; l < count; ++l) {
    const dck_real lhs = dck_barrier_dot(rows[l], u), b = bounds[l];
    const dck_real scale = 1 + (b < 0 ? -b : b) + DCK_SQRT(dck_barrier_dot(rows[l], rows[l])) * u_norm;
    if (!(lhs <= b + tolerance * scale)) return 0;
  }
  return 1;
}

static inline dck_real dck_barrier_det3(dck_real m[3][3]) {
  return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
         m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

/* The candidate with active rows set[0..s): u = nominal - A_S lambda, (A_S^T A_S) lambda =
   A_S^T nominal - b_S. 0 when the Gram matrix is singular or some lambda < 0. */
static inline int dck_barrier_candidate(dck_real rows[][DCK_DIMENSION], const dck_real* bounds, const int* set,
                                        int s, const dck_real* nominal, dck_real singular, dck_real* u) {
  dck_real g[3][3], rhs[3], lambda[3], m[3][3], diagonal = 1, det;
  int a, b, c, r;
  for (a = 0; a < s; ++a) {
    rhs[a] = dck_barrier_dot(rows[set[a]], nominal) - bounds[set[a]];
    for (b = 0; b < s; ++b) g[a][b] = dck_barrier_dot(rows[set[a]], rows[set[b]]);
  }
  for (a = 0; a < s; ++a) diagonal *= g[a][a];
  if (!(diagonal > 0)) return 0;
  if (s == 1) {
    lambda[0] = rhs[0] / g[0][0];
  } else if (s == 2) {
    det = g[0][0] * g[1][1] - g[0][1] * g[1][0];
    if (!(det > singular * diagonal)) return 0;
    lambda[0] = (rhs[0] * g[1][1] - g[0][1] * rhs[1]) / det;
    lambda[1] = (g[0][0] * rhs[1] - rhs[0] * g[1][0]) / det;
  } else {
    det = dck_barrier_det3(g);
    if (!(det > singular * diagonal)) return 0;
    for (c = 0; c < 3; ++c) { /* Cramer's rule */
      for (a = 0; a < 3; ++a)
        for (b = 0; b < 3; ++b) m[a][b] = b == c ? rhs[a] : g[a][b];
      lambda[c] = dck_barrier_det3(m) / det;
    }
  }
  for (a = 0; a < s; ++a)
    if (!(lambda[a] >= 0)) return 0;
  for (r = 0; r < DCK_DIMENSION; ++r) {
    u[r] = nominal[r];
    for (a = 0; a < s; ++a) u[r] -= lambda[a] * rows[set[a]][r];
  }
  return 1;
}

/* One candidate active set: 1 when it gives a KKT point that meets every row (then u holds it). */
static inline int dck_barrier_try(int count, dck_real rows[][DCK_DIMENSION], const dck_real* bounds,
                                  const int* set, int s, const dck_real* nominal, dck_real tolerance,
                                  dck_real singular, dck_real* u) {
  return dck_barrier_candidate(rows, bounds, set, s, nominal, singular, u) &&
         dck_barrier_feasible(count, rows, bounds, u, tolerance);
}

/* The QP over rows[0..count): 0 the nominal command is feasible (u = nominal), 1 constrained,
   2 infeasible (u untouched). Active sets by size, lexicographic within a size: the first KKT
   point is the optimum (strict convexity makes it unique), so the order decides only the work. */
static inline int dck_barrier_qp(int count, dck_real rows[][DCK_DIMENSION], const dck_real* bounds,
                                 const dck_real* nominal, dck_real tolerance, dck_real singular, dck_real* u) {
  int set[3], s, r;
  if (dck_barrier_feasible(count, rows, bounds, nominal, tolerance)) {
    for (r = 0; r < DCK_DIMENSION; ++r) u[r] = nominal[r];
    return 0;
  }
  for (s = 1; s <= DCK_DIMENSION && s <= count; ++s)
    for (set[0] = 0; set[0] < count; ++set[0]) {
      if (s == 1) {
        if (dck_barrier_try(count, rows, bounds, set, 1, nominal, tolerance, singular, u)) return 1;
        continue;
      }
      for (set[1] = set[0] + 1; set[1] < count; ++set[1]) {
        if (s == 2) {
          if (dck_barrier_try(count, rows, bounds, set, 2, nominal, tolerance, singular, u)) return 1;
          continue;
        }
        for (set[2] = set[1] + 1; set[2] < count; ++set[2])
          if (dck_barrier_try(count, rows, bounds, set, 3, nominal, tolerance, singular, u)) return 1;
      }
    }
  return 2;
}

/* Filters agent `agent`'s command (in: the law's, out: the safe one) against the others.
   own: its position as it knows it; known[j * DCK_DIMENSION + r]: agent j's as it knows it
   (entry `agent` unused; non-finite: unknown, left out). ranges[j]: its measured range to j,
   used when heard[j] != 0 (heard may be 0: none): the direction from own - known_j, the length
   measured. velocities (double integrator, else 0): every agent's velocity; the barrier points
   are then q = p + v / gamma and the command is q' (dck_barrier_double_integrator_in).
   Returns 0 (nothing active), 1 (constrained) or 2 (infeasible: command set to 0, hold/brake). */
static inline int dck_barrier_filter(const dck_barrier_config* c, int agents, int agent, const dck_real* own,
                                     const dck_real* known, const dck_real* velocities,
                                     const unsigned char* heard, const dck_real* ranges, dck_real* command) {
  dck_real rows[DCK_BARRIER_ROWS][DCK_DIMENSION], bounds[DCK_BARRIER_ROWS], d2[DCK_SAFETY_NEIGHBOURS];
  dck_real from[DCK_DIMENSION], q[DCK_DIMENSION], e[DCK_DIMENSION], u[DCK_DIMENSION], length, h;
  const dck_real d2_limit = c->distance * c->distance, half_gamma = c->gamma / 2, radius = c->distance / 2;
  int index[DCK_SAFETY_NEIGHBOURS], found = 0, count = 0, j, l, r, at, code;
  for (r = 0; r < DCK_DIMENSION; ++r)
    from[r] = velocities ? own[r] + velocities[agent * DCK_DIMENSION + r] / c->gamma : own[r];
  if (!dck_barrier_finite(from)) return 0;
  /* The k nearest barrier points, ascending by squared distance, ties by index. */
  for (j = 0; j < agents; ++j) {
    if (j == agent) continue;
    for (r = 0; r < DCK_DIMENSION; ++r)
      q[r] = velocities ? known[j * DCK_DIMENSION + r] + velocities[j * DCK_DIMENSION + r] / c->gamma
                        : known[j * DCK_DIMENSION + r];
    if (!dck_barrier_finite(q)) continue;
    for (r = 0; r < DCK_DIMENSION; ++r) e[r] = q[r] - from[r];
    h = dck_barrier_dot(e, e);
    if (found == c->neighbours && !(h < d2[found - 1])) continue; /* j is the larger index on a tie */
    at = found < c->neighbours ? found++ : found - 1;
    while (at > 0 && h < d2[at - 1]) {
      d2[at] = d2[at - 1];
      index[at] = index[at - 1];
      --at;
    }
    d2[at] = h;
    index[at] = j;
  }
  for (l = 0; l < found; ++l) {
    j = index[l];
    for (r = 0; r < DCK_DIMENSION; ++r) e[r] = own[r] - known[j * DCK_DIMENSION + r];
    length = DCK_SQRT(dck_barrier_dot(e, e));
    if (heard && heard[j] && ranges[j] - ranges[j] == 0 && length > 0)
      for (r = 0; r < DCK_DIMENSION; ++r) e[r] *= ranges[j] / length;
    if (velocities)
      for (r = 0; r < DCK_DIMENSION; ++r)
        e[r] += (velocities[agent * DCK_DIMENSION + r] - velocities[j * DCK_DIMENSION + r]) / c->gamma;
    h = dck_barrier_dot(e, e) - d2_limit;
    for (r = 0; r < DCK_DIMENSION; ++r) rows[count][r] = -2 * e[r];
    bounds[count++] = half_gamma * h;
  }
  if (c->walls)
    for (r = 0; r < DCK_DIMENSION; ++r) { /* walls do not move: the whole gamma h */
      for (l = 0; l < DCK_DIMENSION; ++l) rows[count][l] = rows[count + 1][l] = 0;
      rows[count][r] = -1;
      bounds[count++] = c->gamma * (from[r] - c->lower[r] - radius);
      rows[count][r] = 1;
      bounds[count++] = c->gamma * (c->upper[r] - radius - from[r]);
    }
  code = dck_barrier_qp(count, rows, bounds, command, c->tolerance, c->singular, u);
  for (r = 0; r < DCK_DIMENSION; ++r) command[r] = code == 2 ? 0 : u[r];
  return code;
}

/* Single integrator and max_speed > 0: the safe command scaled down to |u| <= max_speed. */
static inline void dck_barrier_speed_limit(dck_real max_speed, dck_real* command) {
  const dck_real speed = DCK_SQRT(dck_barrier_dot(command, command));
  int r;
  if (speed > max_speed)
    for (r = 0; r < DCK_DIMENSION; ++r) command[r] *= max_speed / speed;
}

/* Unicycle (planar): the ranging point's safe command scaled (never clipped per axis) into the
   speed and turn-rate limits (0: none), so every row with b >= 0 stays met. */
static inline void dck_barrier_unicycle_limits(dck_real cos_heading, dck_real sin_heading, dck_real offset,
                                               dck_real max_speed, dck_real max_turn_rate, dck_real* command) {
  dck_real speed = cos_heading * command[0] + sin_heading * command[1];
  dck_real turn = (cos_heading * command[1] - sin_heading * command[0]) / offset, scale = 1;
  if (speed < 0) speed = -speed;
  if (turn < 0) turn = -turn;
  if (max_speed > 0 && speed > max_speed && max_speed / speed < scale) scale = max_speed / speed;
  if (max_turn_rate > 0 && turn > max_turn_rate && max_turn_rate / turn < scale) scale = max_turn_rate / turn;
  command[0] *= scale;
  command[1] *= scale;
}

/* Double integrator a = u - D v: the look-ahead point's command w = q' = v + (u - D v) / gamma. */
static inline void dck_barrier_double_integrator_in(dck_real gamma, const dck_real damping[][DCK_DIMENSION],
                                                    const dck_real* velocity, const dck_real* command,
                                                    dck_real* w) {
  dck_real damped;
  int r, c;
  for (r = 0; r < DCK_DIMENSION; ++r) {
    damped = 0;
    for (c = 0; c < DCK_DIMENSION; ++c) damped += damping[r][c] * velocity[c];
    w[r] = velocity[r] + command[r] / gamma - (1 / gamma) * damped;
  }
}

/* ... and back: u = gamma (w - v) + D v. */
static inline void dck_barrier_double_integrator_out(dck_real gamma, const dck_real damping[][DCK_DIMENSION],
                                                     const dck_real* velocity, const dck_real* w,
                                                     dck_real* command) {
  int r, c;
  for (r = 0; r < DCK_DIMENSION; ++r) {
    command[r] = gamma * (w[r] - velocity[r]);
    for (c = 0; c < DCK_DIMENSION; ++c) command[r] += damping[r][c] * velocity[c];
  }
}

/* The body the safe command goes to (agent_model). */
typedef struct {
  int kind;               /* 0 single integrator, 1 unicycle, 2 double integrator */
  dck_real max_speed;     /* single integrator, unicycle: 0 for none */
  dck_real max_turn_rate; /* unicycle: 0 for none */
  dck_real offset;        /* unicycle: the ranging point's distance ahead of the axle */
  dck_real damping[DCK_DIMENSION][DCK_DIMENSION]; /* double integrator: a = u - D v */
} dck_barrier_body;

/* The filter between the law and the body, as the simulation runs it (docs/theory.md §8.4):
   the single integrator directly (then max_speed); the unicycle through its ranging point
   (then its limits, by one scale); the double integrator through q = p + v / gamma, with
   velocities[j * DCK_DIMENSION + r] every agent's velocity. command: in the law's u, out the
   safe u. Returns dck_barrier_filter's code. */
static inline int dck_barrier_safe_command(const dck_barrier_config* c, const dck_barrier_body* body, int agents,
                                           int agent, const dck_real* own, const dck_real* known,
                                           const dck_real* velocities, const unsigned char* heard,
                                           const dck_real* ranges, dck_real cos_heading, dck_real sin_heading,
                                           dck_real* command) {
  dck_real w[DCK_DIMENSION];
  int code;
  if (body->kind == 2) {
    const dck_real* v = velocities + agent * DCK_DIMENSION;
    dck_barrier_double_integrator_in(c->gamma, body->damping, v, command, w);
    code = dck_barrier_filter(c, agents, agent, own, known, velocities, heard, ranges, w);
    dck_barrier_double_integrator_out(c->gamma, body->damping, v, w, command);
    return code;
  }
  code = dck_barrier_filter(c, agents, agent, own, known, 0, heard, ranges, command);
  if (body->kind == 1)
    dck_barrier_unicycle_limits(cos_heading, sin_heading, body->offset, body->max_speed, body->max_turn_rate,
                                command);
  else if (body->max_speed > 0)
    dck_barrier_speed_limit(body->max_speed, command);
  return code;
}
