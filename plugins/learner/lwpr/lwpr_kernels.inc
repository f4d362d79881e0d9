// LWPR's update and prediction kernels: the activation scan, a field's
// update (one at a time and two at a time), the metric steps and the
// prediction. lwpr_model.cpp includes this file twice, with HANDEYE_ISA
// naming each kernel for its instruction set: once for the baseline, once
// under `#pragma GCC target("avx")` (x86-64). No include guard, on purpose.
// A kernel calls only kernels of its own set, and its helpers (in
// lwpr_model.cpp) are always inlined into it.

template <int N>
void Model::HANDEYE_ISA(repack_metric)(SubModel& sm, std::size_t i) const noexcept {
  // The centre never changes; a diagonal D changes on its diagonal only.
  const std::ptrdiff_t n = N > 0 ? N : n_;
  const double* __restrict D = sm.rfs[i].D.data();
  double* __restrict out = lane(sm, i) + n * kLanes;
  switch (packing_) {
    case Packing::diagonal:
      for (std::ptrdiff_t k = 0; k < n; ++k) out[k * kLanes] = D[k + k * n];
      break;
    case Packing::upper: {
      std::ptrdiff_t k = 0;
#pragma GCC unroll 8
      for (std::ptrdiff_t c = 0; c < n; ++c) {
#pragma GCC unroll 8
        for (std::ptrdiff_t r = 0; r <= c; ++r, ++k) out[k * kLanes] = D[r + c * n];
      }
      break;
    }
    case Packing::full:
#pragma GCC unroll 8
      for (std::ptrdiff_t k = 0; k < n * n; ++k) out[k * kLanes] = D[k];
      break;
  }
}

template <int N>
double Model::HANDEYE_ISA(update_one)(SubModel& sm, const double* xn, double yn) {
  double w_max = 0, w_sec = 0;
  int i_max = -1, i_sec = -1;
  double sum_wy = 0, sum_w = 0;
  const std::size_t count = sm.rfs.size();
  // Read once: the stores below are of doubles, which the compiler would
  // otherwise take as maybe changing these.
  const double q_update = q_update_;
  const Packing packing = packing_;
  const std::size_t stride = stride_;
  const double* packed = sm.packed.data();
  double* __restrict kept = sm.w.data();
  double* __restrict q = q_.data();
  std::size_t* __restrict near = near_.data();
  // Every field's activation before any field learns (a field's update
  // changes its own lane alone), two blocks at a time: each block's sums
  // are one chain of dependent additions, and two chains overlap.
  std::size_t b = 0;
  constexpr std::size_t kBlock = kLanes;
  for (; b + kBlock < count; b += 2 * kBlock) {
    block_quadratic<N, 2>(n_, packing, packed + b * stride, kBlock * stride, xn, q + b);
  }
  if (b < count) block_quadratic<N, 1>(n_, packing, packed + b * stride, kBlock * stride, xn, q + b);
  // The fields whose activation may be above zero, without a branch: the
  // rest have w = 0, which moves neither the largest two nor the learning
  // set. Beyond q_update the Gaussian kernel is not taken; the bisquare is
  // zero from q = 4 (the largest double below 4 is 0x1.fffffffffffffp+1).
  const double q_near = p_.kernel == Kernel::gaussian ? q_update : 0x1.fffffffffffffp+1;
  std::size_t n_near = 0;
  for (std::size_t i = 0; i < count; ++i) {
    kept[i] = 0.0;
    near[n_near] = i;
    n_near += q[i] > q_near ? 0 : 1;
  }
  std::size_t n_active = 0;
  for (std::size_t k = 0; k < n_near; ++k) {
    const std::size_t i = near[k];
    const double w = weight(q[i], q_update);
    kept[i] = w > kUpdateThreshold ? w : 0.0;
    if (w > w_max) {
      w_sec = w_max;
      i_sec = i_max;
      w_max = w;
      i_max = static_cast<int>(i);
    } else if (w > w_sec) {
      w_sec = w;
      i_sec = static_cast<int>(i);
    }
    if (w > kUpdateThreshold) {
      active_[n_active] = i;
      active_w_[n_active] = w;
      ++n_active;
    }
  }
  // The fields learn after the scan (no field's update changes another's
  // activation), two at a time where they can, in the scan's order.
  for (std::size_t k = 0; k < n_active;) {
    const std::size_t i = active_[k];
    if (pairs_ && k + 1 < n_active && pairable(sm.rfs[i], sm.rfs[active_[k + 1]])) {
      const std::size_t j = active_[k + 1];
      HANDEYE_ISA(update_pair)<N>(sm.rfs[i], sm.rfs[j], xn, yn, active_w_[k], active_w_[k + 1], &active_yp_[k]);
      if (p_.update_D) {
        HANDEYE_ISA(repack_metric)<N>(sm, i);
        HANDEYE_ISA(repack_metric)<N>(sm, j);
      }
      k += 2;
    } else {
      active_yp_[k] = HANDEYE_ISA(update_rf)<N>(sm.rfs[i], xn, yn, active_w_[k]);
      if (p_.update_D) HANDEYE_ISA(repack_metric)<N>(sm, i);
      k += 1;
    }
  }
  for (std::size_t k = 0; k < n_active; ++k) {
    if (sm.rfs[active_[k]].trustworthy) {
      sum_wy += active_w_[k] * active_yp_[k];
      sum_w += active_w_[k];
    }
  }
  if (w_max <= p_.w_gen) {
    const ReceptiveField* parent = nullptr;
    if (w_max > 0.1 * p_.w_gen && sm.rfs[static_cast<std::size_t>(i_max)].trustworthy) {
      parent = &sm.rfs[static_cast<std::size_t>(i_max)];
    }
    sm.rfs.push_back(new_rf(xn, yn, parent));
    sm.w.push_back(0.0);
    reserve_active(sm.rfs.size());
    resize_packed(sm);
    pack(sm, sm.rfs.size() - 1);
  } else if (w_sec > p_.w_prune) {
    // The broader of the two (smaller trace of D) goes; the last RF takes its place.
    auto trace = [&](const ReceptiveField& rf) {
      double t = 0;
      for (int i = 0; i < n_; ++i) t += rf.D[i + i * n_];
      return t;
    };
    const int gone = trace(sm.rfs[i_max]) < trace(sm.rfs[i_sec]) ? i_max : i_sec;
    sm.rfs[static_cast<std::size_t>(gone)] = sm.rfs.back();
    sm.rfs.pop_back();
    sm.w[static_cast<std::size_t>(gone)] = sm.w.back();
    sm.w.pop_back();
    resize_packed(sm);
    if (static_cast<std::size_t>(gone) < sm.rfs.size()) pack(sm, static_cast<std::size_t>(gone));
    ++sm.n_pruned;
  }
  return sum_w > 0 ? sum_wy / sum_w : 0.0;
}

template <int N>
double Model::HANDEYE_ISA(update_rf)(ReceptiveField& rf, const double* xn, double yn, double w) {
  const int n = N > 0 ? N : n_;
  const int R = rf.n_reg;
  // The field's arrays and the scratch do not overlap: restrict lets the
  // element-wise loops run two lanes at a time (each lane rounds as a
  // scalar; the sums keep their order).
  double* __restrict mean_x = rf.mean_x.data();
  double* __restrict var_x = rf.var_x.data();
  const double* __restrict c = rf.c.data();
  double* __restrict U = rf.U.data();
  double* __restrict P = rf.P.data();
  double* __restrict SX = rf.SXresYres.data();
  double* __restrict SSX = rf.SSXres.data();
  double* __restrict s_r = rf.s.data();
  double* __restrict xmz = xmz_.data();
  double* __restrict dx = dx_.data();
  double* __restrict z = z_.data();
  double* __restrict e_cv = e_cv_.data();
  double* __restrict res = res_.data();
  // Means, weighted by the discounted old weight.
  const double W = rf.lambda[0] * rf.sum_w[0];
  const double Wp = W + w;
  each_lane<N>(n, [&]<class V>(int i) {
    const V x = load<V>(xn + i);
    const V m = (W * load<V>(mean_x + i) + w * x) / Wp;
    store<V>(mean_x + i, m);
    const V d = x - m;
    store<V>(xmz + i, d);
    store<V>(var_x + i, (W * load<V>(var_x + i) + w * d * d) / Wp);
    store<V>(dx + i, x - load<V>(c + i));
  });
  rf.beta0 = (W * rf.beta0 + w * yn) / Wp;
  const double ymz = yn - rf.beta0;

  // The copies below go two lanes at a time: a pair loaded from two
  // single stores just made waits for them to leave the store buffer (no
  // forwarding), where a pair stored and loaded is forwarded.
  auto copy = [&](double* __restrict to, const double* __restrict from) {
    each_lane<N>(n, [&]<class V>(int i) { store<V>(to + i, load<V>(from + i)); });
  };
  // PLS with the old directions: residual chain and CV errors.
  {
    copy(res, xmz);
    double yres = ymz;
    for (int r = 0; r < R; ++r) {
      copy(z + static_cast<std::ptrdiff_t>(r) * n, res);
      double s = 0;
      for (int i = 0; i < n; ++i) s += U[i + r * n] * res[i];
      s_r[r] = s;
      const double* Pr = P + static_cast<std::ptrdiff_t>(r) * n;
      each_lane<N>(n, [&]<class V>(int i) { store<V>(res + i, load<V>(res + i) - load<V>(Pr + i) * s); });
      yres -= rf.beta[r] * s;
      e_cv[r] = yres;
      rf.sum_w[r] = rf.lambda[r] * rf.sum_w[r] + w;
    }
  }
  // Sufficient statistics and the new directions.
  double ssp_add = 0;
  for (int r = 0; r < R; ++r) {
    const double t = r == 0 ? ymz : e_cv[r - 1];
    const double lam = rf.lambda[r];
    const double slow = 0.9 + 0.1 * lam;
    const double wt = w * t;
    double* SXr = SX + static_cast<std::ptrdiff_t>(r) * n;
    const double* zr = z + static_cast<std::ptrdiff_t>(r) * n;
    each_lane<N>(n, [&]<class V>(int i) { store<V>(SXr + i, slow * load<V>(SXr + i) + wt * load<V>(zr + i)); });
    double norm2 = 0;
    for (int i = 0; i < n; ++i) norm2 += SX[i + r * n] * SX[i + r * n];
    if (norm2 > 1e-24) {
      const double inv = 1.0 / root(norm2);
      double* Ur = U + static_cast<std::ptrdiff_t>(r) * n;
      each_lane<N>(n, [&]<class V>(int i) { store<V>(Ur + i, load<V>(SXr + i) * inv); });
    }
    const double s = s_r[r];
    rf.SSs2[r] = lam * rf.SSs2[r] + w * s * s;
    rf.SSYres[r] = lam * rf.SSYres[r] + w * s * t;
    const double ws = w * s;
    double* SSXr = SSX + static_cast<std::ptrdiff_t>(r) * n;
    double* Pr = P + static_cast<std::ptrdiff_t>(r) * n;
    const double ss2 = rf.SSs2[r];
    each_lane<N>(n, [&]<class V>(int i) {
      const V v = lam * load<V>(SSXr + i) + ws * load<V>(zr + i);
      store<V>(SSXr + i, v);
      store<V>(Pr + i, v / ss2);
    });
    rf.beta[r] = rf.SSYres[r] / ss2;
    ssp_add += (w * s) * (w * s) / ss2;
  }
  rf.SSp = rf.lambda[R - 1] * rf.SSp + ssp_add;

  // The fit with the new directions (its sum over the projections used
  // taken as each s_r is, from the register rather than from s_r's stores).
  const int used = rf.n_data[R - 1] > 2.0 * n ? R : R - 1;
  double fit = 0;
  {
    copy(res, xmz);
    for (int r = 0; r < R; ++r) {
      double s = 0;
      for (int i = 0; i < n; ++i) s += U[i + r * n] * res[i];
      s_r[r] = s;
      if (r < used) fit += rf.beta[r] * s;
      const double* Pr = P + static_cast<std::ptrdiff_t>(r) * n;
      each_lane<N>(n, [&]<class V>(int i) { store<V>(res + i, load<V>(res + i) - load<V>(Pr + i) * s); });
    }
  }
  const double e = ymz - fit;
  const double e_cv_used = used > 0 ? e_cv[used - 1] : ymz;
  if (rf.n_data[0] * (1.0 - rf.lambda[0]) > 0.1) {
    rf.sum_e2 = rf.lambda[R - 1] * rf.sum_e2 + w * e * e;
    for (int r = 0; r < R; ++r)
      rf.sum_e_cv2[r] = rf.lambda[r] * rf.sum_e_cv2[r] + w * e_cv[r] * e_cv[r];
  }
  if (rf.n_data[0] > 2.0 * n) rf.trustworthy = true;
  const double yp = fit + rf.beta0;

  if (p_.update_D) HANDEYE_ISA(update_distance_metric)<N>(rf, dx, w, e_cv_used, e, used);
  add_projection_if_due(rf);
  for (int r = 0; r < rf.n_reg; ++r) {
    rf.n_data[r] = rf.lambda[r] * rf.n_data[r] + 1.0;
    rf.lambda[r] = p_.tau_lambda * rf.lambda[r] + (1.0 - p_.tau_lambda) * p_.final_lambda;
  }
  return yp;
}

// The step on M, every element on and above the diagonal (or the diagonal
// with diag_only), then D = MᵀM. Every derivative is taken at the M before
// this step. Element (a, c) reads only row a of M, so each row's sums are
// taken before the row changes. Each sum adds the terms of the derivation
// in its order, and each product groups its factors as written there (the
// factors that depend on c alone, or on nothing, are formed once), so the
// bits are those of one loop per element.
//
// Rows a and a + 1 are taken side by side, one a lane (M_ai and M_a+1,i
// are neighbours in column i): their sums run over i ≥ a and i ≥ a + 1,
// so column a's term is row a's alone and goes into lane 0 first, and from
// there each lane adds its row's terms in its order. Element (a, a) is row
// a's alone, and is taken from lane 0.
template <int N>
void Model::HANDEYE_ISA(metric_step_full)(ReceptiveField& rf, const double* dx, double wW, double trans_mul,
                             double dJ1dw, double d2J1dw2, double dwdq, double d2wdq2, double penalty) {
  const int n = N > 0 ? N : n_;
  double* M = rf.M.data();
  const double* D = rf.D.data();
  const double max_M = max_abs(M, n * n);
  // Per column: the second derivative's c-only terms; per row pair and
  // column, MD_c, sq_c and 2 M_ai² (two lanes); per element: the gradient
  // and second derivative, laid out as M.
  double* wdx2 = metric_scratch_.data();  // 2 (dw/dq) dx_c², the curvature of q in M_ac
  double* D2 = wdx2 + n;                   // 2 D_cc
  const std::ptrdiff_t n2 = 2 * static_cast<std::ptrdiff_t>(n);
  double* MD = D2 + n;
  double* sq = MD + n2;
  double* two_m2 = sq + n2;
  double* g = two_m2 + n2;
  double* d2J = g + static_cast<std::ptrdiff_t>(n) * n;
  const bool meta = p_.meta;
  const bool diag_only = p_.diag_only;
#pragma GCC unroll 8
  for (int c = 0; c < n; ++c) {
    wdx2[c] = 2.0 * dwdq * dx[c] * dx[c];
    D2[c] = 2.0 * D[c + c * n];
  }
  const double p4 = 4.0 * penalty;
  const double p2 = 2.0 * penalty;
  const double mt = p_.meta_rate * trans_mul;
  // Row a (V = double), or rows a and a + 1 (V = Pair). diag_only learns
  // the diagonal alone, row by row.
  // Element (r, c) of M, and value i of a row pair's per-column scratch.
  auto el = [&](int r, int c) { return r + static_cast<std::ptrdiff_t>(c) * n; };
  auto rows = [&]<class V>(int a) __attribute__((always_inline)) {
    constexpr std::ptrdiff_t L = std::is_same_v<V, Pair> ? 2 : 1;
    const double Maa = M[a + a * n];
    auto row_a = [](V v) {
      if constexpr (L > 1) {
        return v[0];
      } else {
        return v;
      }
    };
    auto first = [](double v) {
      if constexpr (L > 1) {
        return V{v, 0.0};
      } else {
        return v;
      }
    };
    // q = Σ_a (Σ_{i≥a} M_ai dx_i)², so dq/dM_ac = 2 dx_c Σ_{i≥a} M_ai dx_i.
    V Mdx = first(0.0 + Maa * dx[a]);
#pragma GCC unroll 8
    for (int i = a + 1; i < n; ++i) Mdx += load<V>(M + el(a, i)) * dx[i];
    const V Mdx2 = 2.0 * Mdx;
    const int c_end = diag_only ? a + 1 : n;
    double MD_aa = 0;
#pragma GCC unroll 8
    for (int i = a; i < n; ++i) MD_aa += M[a + i * n] * D[i + a * n];
#pragma GCC unroll 8
    for (int c = a + 1; c < c_end; ++c) {
      V s = first(0.0 + Maa * D[a + c * n]);
#pragma GCC unroll 8
      for (int i = a + 1; i < n; ++i) s += load<V>(M + el(a, i)) * D[i + c * n];
      store<V>(MD + L * c, s);
    }
    double sq_aa = 0;
    if (meta) {
      // sq_c = Σ_{i≥a} k_i M_ai², k_i = 4 where i = c, else 2: the terms
      // before c are the same for every c (a running prefix), and each
      // 2 M_ai² is formed once (the same bits every time it is added).
      const double two_m2_aa = 2.0 * Maa * Maa;
#pragma GCC unroll 8
      for (int i = a + 1; i < n; ++i) {
        const V mi = load<V>(M + el(a, i));
        store<V>(two_m2 + L * i, 2.0 * mi * mi);
      }
      sq_aa = 0.0 + 4.0 * Maa * Maa;
#pragma GCC unroll 8
      for (int i = a + 1; i < n; ++i) sq_aa += two_m2[L * i];  // lane 0: row a's
      V prefix = first(0.0 + two_m2_aa);
#pragma GCC unroll 8
      for (int c = a + 1; c < c_end; ++c) {
        const V mc = load<V>(M + el(a, c));
        V s = prefix + 4.0 * mc * mc;
#pragma GCC unroll 8
        for (int i = c + 1; i < n; ++i) s += load<V>(two_m2 + L * i);
        store<V>(sq + L * c, s);
        prefix += load<V>(two_m2 + L * c);
      }
    }
    // The gradient and second derivative of element (a, c) from its row's
    // sums: T is double for (a, a), V for (a, c) and (a + 1, c).
    auto element = [&]<class T>(int c, T Mdx2_r, T MD_c, T sq_c) __attribute__((always_inline)) {
      const T dqdM = Mdx2_r * dx[c];
      const T dwdM = dwdq * dqdM;
      const std::ptrdiff_t k = el(a, c);
      store<T>(g + k, wW * (p4 * MD_c) + dJ1dw * dwdM);
      if (meta) {
        // Diagonal second derivatives of w and of the penalty in M_ac.
        const T d2J2dM2 = p2 * (D2[c] + sq_c);
        const T d2wdM2 = d2wdq2 * dqdM * dqdM + wdx2[c];
        store<T>(d2J + k, d2wdM2 * dJ1dw + dwdM * dwdM * d2J1dw2 + wW * d2J2dM2);
      }
    };
    element.template operator()<double>(a, row_a(Mdx2), MD_aa, sq_aa);
#pragma GCC unroll 8
    for (int c = a + 1; c < c_end; ++c)
      element.template operator()<V>(c, Mdx2, load<V>(MD + L * c), meta ? load<V>(sq + L * c) : V{});
  };
  // Row by row (diag_only), else two rows at a time and a last one alone;
  // with N fixed, each row's loops are unrolled with a known a.
  if constexpr (N > 0) {
    [&]<int... A>(std::integer_sequence<int, A...>) {
      if (diag_only) {
        (rows.template operator()<double>(A), ...);
        return;
      }
      ([&] {
        if constexpr (A % 2 == 0 && A + 1 < N) {
          rows.template operator()<Pair>(A);
        } else if constexpr (A % 2 == 0) {
          rows.template operator()<double>(A);
        }
      }(), ...);
    }(std::make_integer_sequence<int, N>{});
  } else if (diag_only) {
    for (int a = 0; a < n; ++a) rows.template operator()<double>(a);
  } else {
    int a = 0;
    for (; a + 1 < n; a += 2) rows.template operator()<Pair>(a);
    if (a < n) rows.template operator()<double>(a);
  }
  element_steps(rf, [&](auto f) { for_learning<N>(n, diag_only, f); }, g, d2J, meta, mt, trans_mul, max_M);
  rebuild_D<N>(rf, n, false);
}

// The same step for a diagonal M (diag_only from a diagonal init_D): only
// M_aa changes, each sum keeps its one non-zero term (the others are zero,
// and every sum starts at +0, so the bits are those of the full step), and
// M_aa is read before it changes and by no other element's derivative.
template <int N>
void Model::HANDEYE_ISA(metric_step_diagonal)(ReceptiveField& rf, const double* dx, double wW, double trans_mul,
                                 double dJ1dw, double d2J1dw2, double dwdq, double d2wdq2, double penalty) {
  const int n = N > 0 ? N : n_;
  double* M = rf.M.data();
  double* D = rf.D.data();
  double max_M = 0;
  for (int a = 0; a < n; ++a) max_M = std::max(max_M, std::fabs(M[a + a * n]));
  const bool meta = p_.meta;
  const double mt = p_.meta_rate * trans_mul;
  double* g = metric_scratch_.data();  // laid out as M
  double* d2J = g + static_cast<std::ptrdiff_t>(n) * n;
  for (int a = 0; a < n; ++a) {
    const int k = a + a * n;
    const double m = M[k];
    double Mdx = 0;
    Mdx += m * dx[a];
    const double dqdM = 2.0 * Mdx * dx[a];
    const double dwdM = dwdq * dqdM;
    double MD = 0;
    MD += m * D[k];
    const double dJ2dM = 4.0 * penalty * MD;
    g[k] = wW * dJ2dM + dJ1dw * dwdM;
    if (meta) {
      double sq = 0;
      sq += 4.0 * m * m;
      const double d2J2dM2 = 2.0 * penalty * (2.0 * D[k] + sq);
      const double d2wdM2 = d2wdq2 * dqdM * dqdM + 2.0 * dwdq * dx[a] * dx[a];
      d2J[k] = d2wdM2 * dJ1dw + dwdM * dwdM * d2J1dw2 + wW * d2J2dM2;
    }
  }
  element_steps(rf, [&](auto f) { for_learning<N>(n, true, f); }, g, d2J, meta, mt, trans_mul, max_M);
  rebuild_D<N>(rf, n, true);
}

// The divisions go two at a time (one divpd where there is SSE2): each lane
// divides as the scalar would, and the divider, which takes one division
// at a time whatever its width, is what an update waits for most.
template <int N>
void Model::HANDEYE_ISA(update_distance_metric)(ReceptiveField& rf, const double* dx, double w, double e_cv,
                                   double e, int used) {
  const int R = rf.n_reg;
  if (!(rf.n_data[0] * (1.0 - rf.lambda[0]) > 0.1)) return;
  char* ok = ok_.data();
  // Ps_r = s_r / SSs2_r and s_r² / SSs2_r, for every projection (a young
  // one's are not used).
  double* __restrict ps = ps_.data();
  double* __restrict ps2 = ps + R;
  {
    const double* __restrict s = rf.s.data();
    const double* __restrict SSs2 = rf.SSs2.data();
    each_lane<0>(R, [&]<class V>(int r) {
      const V sr = load<V>(s + r);
      const V S = load<V>(SSs2 + r);
      store<V>(ps + r, sr / S);
      store<V>(ps2 + r, sr * sr / S);
    });
  }
  double h = 0;
  for (int r = 0; r < R; ++r) {
    ok[r] = static_cast<char>(rf.n_data[r] * (1.0 - rf.lambda[0]) > 0.1 ? 1 : 0);
    if (ok[r]) h += ps2[r];
  }
  h *= w;
  const double W = rf.sum_w[0];
  const double E = rf.sum_e_cv2[static_cast<std::size_t>(std::max(used, 1) - 1)];
  const Pair ratio_EW = Pair{rf.sum_e2, -E} / Pair{E + 1e-10, W};  // sum_e2 / (E + 1e-10), -E / W
  const double ratio = ratio_EW[0];
  const double trans_mul = std::min(1.0, ratio * ratio * ratio * ratio);
  // dJ1/dw, and for meta-learning its second derivative, from the LOO
  // traces of the directions that have seen enough data.
  double loo = 0, Ps_H = 0, Ps_s = 0;
  for (int r = 0; r < R; ++r) {
    if (!ok[r]) continue;
    const double sr = ps[r];
    loo += 2.0 * e * sr * rf.H[r] + 2.0 * sr * sr * rf.r[r];
    Ps_H += sr * rf.H[r];
    Ps_s += sr * rf.s[r];
  }
  // (-E/W + e_cv² - loo) / W, and -e Ps_H / W for the second derivative.
  const Pair dJ = Pair{ratio_EW[1] + e_cv * e_cv - loo, -e * Ps_H} / W;
  const double dJ1dw = dJ[0];
  double d2J1dw2 = 0;
  if (p_.meta) {
    // Σ_r (−Ps_r e/W − 2 Ps_r e (sᵀPs)) H_r, with e factored out.
    const double Ps2_s_H = dJ[1] - 2.0 * e * Ps_s * Ps_H;
    const double W2 = W * W;
    const Pair a = Pair{2.0, -e_cv * e_cv} / Pair{W, W2};                       // 2/W, -e_cv²/W2
    const Pair b = Pair{h, e_cv * e_cv - 2.0 * e * Ps_H} / Pair{w, W2};          // h/w, (...)/W2
    d2J1dw2 = a[1] - a[0] * Ps2_s_H + a[0] * e * e * b[0] - b[1] + E / (W2 * W);
  }
  // w(q): first and second derivative in q.
  double dwdq = 0, d2wdq2 = 0;
  if (p_.kernel == Kernel::gaussian) {
    dwdq = -0.5 * w;
    d2wdq2 = 0.25 * w;
  } else {
    dwdq = -0.5 * std::sqrt(w);
    d2wdq2 = 0.125;
  }
  const Pair inv_wW = Pair{1.0, w} / Pair{1.0 - h, W};  // 1 / (1 - h), w / W
  if (diagonal_) {
    HANDEYE_ISA(metric_step_diagonal)<N>(rf, dx, inv_wW[1], trans_mul, dJ1dw, d2J1dw2, dwdq, d2wdq2, penalty_);
  } else {
    HANDEYE_ISA(metric_step_full)<N>(rf, dx, inv_wW[1], trans_mul, dJ1dw, d2J1dw2, dwdq, d2wdq2, penalty_);
  }
  const double inv = inv_wW[0];
  // The LOO traces of the directions that have seen enough data only, as
  // the gradient above uses them (a young direction's stay as they are).
  for (int r = 0; r < R; ++r) {
    if (!ok[r]) continue;
    rf.H[r] = rf.lambda[r] * rf.H[r] + w * inv * rf.s[r] * e_cv * trans_mul;
    rf.r[r] = rf.lambda[r] * rf.r[r] + w * w * e_cv * e_cv * inv * rf.s[r] * rf.s[r] * trans_mul;
  }
}

// update_rf and update_distance_metric for two fields at once, lane 0 the
// first and lane 1 the second: each lane's operations are the one-field
// path's, in its order and grouping, so each field's bits are those it
// would have alone. One field's chain of dependent divisions, square roots
// and exp calls is what a field update waits on; two in one instruction
// stream overlap. The values are gathered from each field's arrays and
// scattered back (Two), the update's own values kept side by side in
// pair_scratch_.
template <int N>
void Model::HANDEYE_ISA(update_pair)(ReceptiveField& fa, ReceptiveField& fb, const double* xn, double yn, double wa,
                        double wb, double* yp) {
  using RF = ReceptiveField;
  const int n = N > 0 ? N : n_;
  const int R = fa.n_reg;
  const std::ptrdiff_t n2 = 2 * static_cast<std::ptrdiff_t>(n);  // a Pair per value: scratch offsets
  const std::ptrdiff_t R2 = 2 * static_cast<std::ptrdiff_t>(R);
  const Two t{fa, fb};
  const Pair w{wa, wb};
  double* xmz = pair_scratch_.data();
  double* dx = xmz + n2;
  double* res = dx + n2;
  double* z = res + n2;
  double* e_cv = z + R2 * n;
  double* s_r = e_cv + R2;
  const Pair W = t.get(&RF::lambda, 0) * t.get(&RF::sum_w, 0);
  const Pair Wp = W + w;
#pragma GCC unroll 8
  for (int i = 0; i < n; ++i) {
    const double x = xn[i];
    const Pair m = (W * t.get(&RF::mean_x, i) + w * x) / Wp;
    t.set(&RF::mean_x, i, m);
    const Pair d = x - m;
    put2(xmz, i, d);
    t.set(&RF::var_x, i, (W * t.get(&RF::var_x, i) + w * d * d) / Wp);
    put2(dx, i, x - t.get(&RF::c, i));
  }
  const Pair beta0 = (W * t.get(&RF::beta0) + w * yn) / Wp;
  t.set(&RF::beta0, beta0);
  const Pair ymz = yn - beta0;
  {
#pragma GCC unroll 8
    for (int i = 0; i < n; ++i) put2(res, i, at2(xmz, i));
    Pair yres = ymz;
#pragma GCC unroll 8
    for (int r = 0; r < R; ++r) {
      Pair s = {};
#pragma GCC unroll 8
      for (int i = 0; i < n; ++i) {
        const Pair ri = at2(res, i);
        put2(z, i + r * n, ri);
        s += t.get(&RF::U, i + r * n) * ri;
      }
      put2(s_r, r, s);
#pragma GCC unroll 8
      for (int i = 0; i < n; ++i) put2(res, i, at2(res, i) - t.get(&RF::P, i + r * n) * s);
      yres -= t.get(&RF::beta, r) * s;
      put2(e_cv, r, yres);
      t.set(&RF::sum_w, r, t.get(&RF::lambda, r) * t.get(&RF::sum_w, r) + w);
    }
  }
  Pair ssp_add = {};
#pragma GCC unroll 8
  for (int r = 0; r < R; ++r) {
    const Pair tt = r == 0 ? ymz : at2(e_cv, r - 1);
    const Pair lam = t.get(&RF::lambda, r);
    const Pair slow = 0.9 + 0.1 * lam;
    const Pair wt = w * tt;
    Pair norm2 = {};
#pragma GCC unroll 8
    for (int i = 0; i < n; ++i) {
      const Pair v = slow * t.get(&RF::SXresYres, i + r * n) + wt * at2(z, i + r * n);
      t.set(&RF::SXresYres, i + r * n, v);
      norm2 += v * v;
    }
    const auto big = norm2 > 1e-24;
    if (big[0] || big[1]) {
      const Pair inv = 1.0 / root2(norm2);
#pragma GCC unroll 8
      for (int i = 0; i < n; ++i) {
        const Pair u = t.get(&RF::SXresYres, i + r * n) * inv;
        t.set(&RF::U, i + r * n, big ? u : t.get(&RF::U, i + r * n));
      }
    }
    const Pair s = at2(s_r, r);
    const Pair ss2 = lam * t.get(&RF::SSs2, r) + w * s * s;
    t.set(&RF::SSs2, r, ss2);
    const Pair syr = lam * t.get(&RF::SSYres, r) + w * s * tt;
    t.set(&RF::SSYres, r, syr);
    const Pair ws = w * s;
#pragma GCC unroll 8
    for (int i = 0; i < n; ++i) {
      const Pair v = lam * t.get(&RF::SSXres, i + r * n) + ws * at2(z, i + r * n);
      t.set(&RF::SSXres, i + r * n, v);
      t.set(&RF::P, i + r * n, v / ss2);
    }
    t.set(&RF::beta, r, syr / ss2);
    ssp_add += (w * s) * (w * s) / ss2;
  }
  t.set(&RF::SSp, t.get(&RF::lambda, R - 1) * t.get(&RF::SSp) + ssp_add);
  const int used = fa.n_data[R - 1] > 2.0 * n ? R : R - 1;
  Pair fit = {};
  {
#pragma GCC unroll 8
    for (int i = 0; i < n; ++i) put2(res, i, at2(xmz, i));
#pragma GCC unroll 8
    for (int r = 0; r < R; ++r) {
      Pair s = {};
#pragma GCC unroll 8
      for (int i = 0; i < n; ++i) s += t.get(&RF::U, i + r * n) * at2(res, i);
      t.set(&RF::s, r, s);
      if (r < used) fit += t.get(&RF::beta, r) * s;
#pragma GCC unroll 8
      for (int i = 0; i < n; ++i) put2(res, i, at2(res, i) - t.get(&RF::P, i + r * n) * s);
    }
  }
  const Pair e = ymz - fit;
  const Pair e_cv_used = used > 0 ? at2(e_cv, used - 1) : ymz;
  const bool loo = fa.n_data[0] * (1.0 - fa.lambda[0]) > 0.1;  // the same for b (pairable)
  if (loo) {
    t.set(&RF::sum_e2, t.get(&RF::lambda, R - 1) * t.get(&RF::sum_e2) + w * e * e);
#pragma GCC unroll 8
    for (int r = 0; r < R; ++r) {
      const Pair ec = at2(e_cv, r);
      t.set(&RF::sum_e_cv2, r, t.get(&RF::lambda, r) * t.get(&RF::sum_e_cv2, r) + w * ec * ec);
    }
  }
  for (ReceptiveField* f : {&fa, &fb}) {
    if (f->n_data[0] > 2.0 * n) f->trustworthy = true;
  }
  const Pair y = fit + beta0;
  yp[0] = y[0];
  yp[1] = y[1];

  if (p_.update_D && loo) {
    // update_distance_metric, both lanes.
    char* ok = ok_.data();  // the same for both fields (pairable)
#pragma GCC unroll 8
    for (int r = 0; r < R; ++r) ok[r] = static_cast<char>(fa.n_data[r] * (1.0 - fa.lambda[0]) > 0.1 ? 1 : 0);
    Pair h = {};
#pragma GCC unroll 8
    for (int r = 0; r < R; ++r) {
      if (!ok[r]) continue;
      const Pair sr = t.get(&RF::s, r);
      h += sr * sr / t.get(&RF::SSs2, r);
    }
    h *= w;
    const Pair Wm = t.get(&RF::sum_w, 0);
    const int iE = std::max(used, 1) - 1;
    const Pair E = t.get(&RF::sum_e_cv2, iE);
    const Pair ratio = t.get(&RF::sum_e2) / (E + 1e-10);
    const Pair mEW = -E / Wm;
    const Pair trans_mul = min_of<Pair>(lanes_of(1.0), ratio * ratio * ratio * ratio);
    Pair loo_sum = {}, Ps_H = {}, Ps_s = {};
#pragma GCC unroll 8
    for (int r = 0; r < R; ++r) {
      if (!ok[r]) continue;
      const Pair sr = t.get(&RF::s, r) / t.get(&RF::SSs2, r);
      const Pair H = t.get(&RF::H, r);
      loo_sum += 2.0 * e * sr * H + 2.0 * sr * sr * t.get(&RF::r, r);
      Ps_H += sr * H;
      Ps_s += sr * t.get(&RF::s, r);
    }
    const Pair ec = e_cv_used;
    const Pair dJ1dw = (mEW + ec * ec - loo_sum) / Wm;
    const Pair dJ2 = (-e * Ps_H) / Wm;
    Pair d2J1dw2 = {};
    if (p_.meta) {
      const Pair Ps2_s_H = dJ2 - 2.0 * e * Ps_s * Ps_H;
      const Pair W2 = Wm * Wm;
      const Pair a0 = 2.0 / Wm;
      const Pair a1 = -ec * ec / W2;
      const Pair b0 = h / w;
      const Pair b1 = (ec * ec - 2.0 * e * Ps_H) / W2;
      d2J1dw2 = a1 - a0 * Ps2_s_H + a0 * e * e * b0 - b1 + E / (W2 * Wm);
    }
    Pair dwdq = {}, d2wdq2 = {};
    if (p_.kernel == Kernel::gaussian) {
      dwdq = -0.5 * w;
      d2wdq2 = 0.25 * w;
    } else {
      dwdq = -0.5 * root2(w);
      d2wdq2 = lanes_of(0.125);
    }
    const Pair inv = 1.0 / (1.0 - h);
    const Pair wW = w / Wm;
    // The metric step, both lanes (metric_step_diagonal or
    // metric_step_full, and element_steps, one element at a time: an
    // element's passes depend on its own values alone).
    const Pair mt = p_.meta_rate * trans_mul;
    const double penalty = penalty_;
    // Each element's gradient and second derivative (laid out as M), then
    // the element passes over all of them, so that the exp calls run back
    // to back with little to keep across them.
    double* g2 = s_r + R2 + 5 * n2;
    double* d2J2 = g2 + 2 * static_cast<std::ptrdiff_t>(n) * n;
    const bool diag_only = diagonal_ || p_.diag_only;
    auto elements = [&](auto f) {
#pragma GCC unroll 8
      for (int a = 0; a < n; ++a) {
        const int c_end = diag_only ? a + 1 : n;
#pragma GCC unroll 8
        for (int c = a; c < c_end; ++c) f(a + c * n);
      }
    };
    auto steps = [&](Pair limit) {
      if (p_.meta) {
        elements([&](int k) {
          const Pair st = clamp_to<Pair>(mt * at2(g2, k) * t.get(&RF::h, k), -0.1, 0.1);
          t.set(&RF::b, k, clamp_to<Pair>(t.get(&RF::b, k) - st, -10.0, 10.0));
        });
        elements([&](int k) {
          fa.alpha[static_cast<std::size_t>(k)] = expo(fa.b[static_cast<std::size_t>(k)]);
          fb.alpha[static_cast<std::size_t>(k)] = expo(fb.b[static_cast<std::size_t>(k)]);
        });
        elements([&](int k) {
          const Pair alpha = t.get(&RF::alpha, k);
          const Pair decay = max_of<Pair>(Pair{}, Pair{} + 1.0 - alpha * at2(d2J2, k) * trans_mul);
          t.set(&RF::h, k, t.get(&RF::h, k) * decay - alpha * at2(g2, k) * trans_mul);
        });
      }
      elements([&](int k) {
        const Pair alpha = t.get(&RF::alpha, k);
        const Pair m = t.get(&RF::M, k);
        const Pair delta = alpha * trans_mul * at2(g2, k);
        const auto over = delta > limit;
        t.set(&RF::alpha, k, over ? alpha * 0.5 : alpha);
        t.set(&RF::M, k, over ? m : m - delta);
      });
    };
    if (diagonal_) {
      Pair max_M = {};
#pragma GCC unroll 8
      for (int a = 0; a < n; ++a) {
        const Pair m = t.get(&RF::M, a + a * n);
        max_M = max_of<Pair>(max_M, Pair{std::fabs(m[0]), std::fabs(m[1])});
      }
      const Pair limit = 0.1 * max_M;
#pragma GCC unroll 8
      for (int a = 0; a < n; ++a) {
        const int k = a + a * n;
        const Pair m = t.get(&RF::M, k);
        const Pair dxa = at2(dx, a);
        Pair Mdx = {};
        Mdx += m * dxa;
        const Pair dqdM = 2.0 * Mdx * dxa;
        const Pair dwdM = dwdq * dqdM;
        const Pair Dk = t.get(&RF::D, k);
        Pair MD = {};
        MD += m * Dk;
        const Pair dJ2dM = 4.0 * penalty * MD;
        const Pair g = wW * dJ2dM + dJ1dw * dwdM;
        Pair d2J = {};
        if (p_.meta) {
          Pair sq = {};
          sq += 4.0 * m * m;
          const Pair d2J2dM2 = 2.0 * penalty * (2.0 * Dk + sq);
          const Pair d2wdM2 = d2wdq2 * dqdM * dqdM + 2.0 * dwdq * dxa * dxa;
          d2J = d2wdM2 * dJ1dw + dwdM * dwdM * d2J1dw2 + wW * d2J2dM2;
        }
        put2(g2, k, g);
        put2(d2J2, k, d2J);
      }
      steps(limit);
      for (ReceptiveField* f : {&fa, &fb}) rebuild_D<N>(*f, n, true);
    } else if (n <= 3) {
      double* MDp = s_r + R2;
      double* sqp = MDp + n2;
      double* wdx2 = sqp + n2;
      double* D2 = wdx2 + n2;
      double* two_m2 = D2 + n2;
      const Pair max_M{max_abs(fa.M.data(), n * n), max_abs(fb.M.data(), n * n)};
      const Pair limit = 0.1 * max_M;
#pragma GCC unroll 8
      for (int c = 0; c < n; ++c) {
        const Pair dxc = at2(dx, c);
        put2(wdx2, c, 2.0 * dwdq * dxc * dxc);
        put2(D2, c, 2.0 * t.get(&RF::D, c + c * n));
      }
      const double p4 = 4.0 * penalty;
      const double p2 = 2.0 * penalty;
#pragma GCC unroll 8
      for (int a = 0; a < n; ++a) {
        Pair Mdx = {};
#pragma GCC unroll 8
        for (int i = a; i < n; ++i) Mdx += t.get(&RF::M, a + i * n) * at2(dx, i);
        const Pair Mdx2 = 2.0 * Mdx;
        const int c_end = diag_only ? a + 1 : n;
#pragma GCC unroll 8
        for (int c = a; c < c_end; ++c) {
          Pair sum = {};
#pragma GCC unroll 8
          for (int i = a; i < n; ++i) sum += t.get(&RF::M, a + i * n) * t.get(&RF::D, i + c * n);
          put2(MDp, c, sum);
        }
        if (p_.meta) {
#pragma GCC unroll 8
          for (int i = a; i < n; ++i) {
            const Pair mi = t.get(&RF::M, a + i * n);
            put2(two_m2, i, 2.0 * mi * mi);
          }
          Pair prefix = {};
#pragma GCC unroll 8
          for (int c = a; c < c_end; ++c) {
            const Pair mc = t.get(&RF::M, a + c * n);
            Pair sum = prefix + 4.0 * mc * mc;
#pragma GCC unroll 8
            for (int i = c + 1; i < n; ++i) sum += at2(two_m2, i);
            put2(sqp, c, sum);
            prefix += at2(two_m2, c);
          }
        }
#pragma GCC unroll 8
        for (int c = a; c < c_end; ++c) {
          const Pair dqdM = Mdx2 * at2(dx, c);
          const Pair dwdM = dwdq * dqdM;
          const int k = a + c * n;
          const Pair g = wW * (p4 * at2(MDp, c)) + dJ1dw * dwdM;
          Pair d2J = {};
          if (p_.meta) {
            const Pair d2J2dM2 = p2 * (at2(D2, c) + at2(sqp, c));
            const Pair d2wdM2 = d2wdq2 * dqdM * dqdM + at2(wdx2, c);
            d2J = d2wdM2 * dJ1dw + dwdM * dwdM * d2J1dw2 + wW * d2J2dM2;
          }
          put2(g2, k, g);
          put2(d2J2, k, d2J);
        }
      }
      steps(limit);
      for (ReceptiveField* f : {&fa, &fb}) rebuild_D<N>(*f, n, false);
    } else {
      // With more inputs the full metric's step is long enough to keep the
      // machine busy field by field, and its lanes cost more in gathers
      // than they overlap: each field takes it alone.
      double* dxa = s_r + R2;
      double* dxb = dxa + n;
#pragma GCC unroll 8
      for (int i = 0; i < n; ++i) {
        const Pair d = at2(dx, i);
        dxa[i] = d[0];
        dxb[i] = d[1];
      }
      HANDEYE_ISA(metric_step_full)<N>(fa, dxa, wW[0], trans_mul[0], dJ1dw[0], d2J1dw2[0], dwdq[0], d2wdq2[0], penalty);
      HANDEYE_ISA(metric_step_full)<N>(fb, dxb, wW[1], trans_mul[1], dJ1dw[1], d2J1dw2[1], dwdq[1], d2wdq2[1], penalty);
    }
#pragma GCC unroll 8
    for (int r = 0; r < R; ++r) {
      if (!ok[r]) continue;
      const Pair sr = t.get(&RF::s, r);
      t.set(&RF::H, r, t.get(&RF::lambda, r) * t.get(&RF::H, r) + w * inv * sr * ec * trans_mul);
      t.set(&RF::r, r, t.get(&RF::lambda, r) * t.get(&RF::r, r) + w * w * ec * ec * inv * sr * sr * trans_mul);
    }
  }
  for (ReceptiveField* f : {&fa, &fb}) {
    add_projection_if_due(*f);
#pragma GCC unroll 8
    for (int r = 0; r < f->n_reg; ++r) {
      f->n_data[r] = f->lambda[r] * f->n_data[r] + 1.0;
      f->lambda[r] = p_.tau_lambda * f->lambda[r] + (1.0 - p_.tau_lambda) * p_.final_lambda;
    }
  }
}

template <int N>
double Model::HANDEYE_ISA(predict_n)(const double* x, double* y, double* conf, double cutoff) const {
  const int n = N > 0 ? N : n_;
  std::array<double, kStackInputs> xs{}, rs{};
  std::vector<double> xh, rh;  // only for more inputs than the stack holds
  double* xn = xs.data();
  double* res = rs.data();
  if (n_ > kStackInputs) {
    xh.resize(static_cast<std::size_t>(n_));
    rh.resize(static_cast<std::size_t>(n_));
    xn = xh.data();
    res = rh.data();
  }
  for (int i = 0; i < n_; ++i) xn[i] = x[i] / p_.norm_in[i];
  double max_w = 0;
  const double q_skip = skip_beyond(cutoff);
  for (int d = 0; d < p_.n_out; ++d) {
    double sw = 0, swy = 0, swy2 = 0, sws2 = 0;
    const double* packed = sub_[d].packed.data();
    double q[2 * kLanes];
    for (std::size_t f = 0; f < sub_[d].rfs.size(); ++f) {
      const ReceptiveField& rf = sub_[d].rfs[f];
      if (f % kLanes == 0) block_quadratic<N, 1>(n_, packing_, packed + f * stride_, kLanes * stride_, xn, q);
      const double w = weight(q[f % kLanes], q_skip);
      max_w = std::max(max_w, w);
      if (!(w > cutoff) || !rf.trustworthy) continue;
      const int R = rf.n_reg;
      const int used = rf.n_data[R - 1] > 2.0 * n ? R : R - 1;
      for (int i = 0; i < n; ++i) res[i] = xn[i] - rf.mean_x[i];
      double yp = rf.beta0, lever = 0;
      for (int r = 0; r < used; ++r) {
        double s = 0;
        for (int i = 0; i < n; ++i) s += rf.U[i + r * n] * res[i];
        for (int i = 0; i < n; ++i) res[i] -= rf.P[i + r * n] * s;
        yp += rf.beta[r] * s;
        lever += s * s / rf.SSs2[r];
      }
      sw += w;
      swy += w * yp;
      if (conf != nullptr) {
        const auto k = static_cast<std::size_t>(std::max(used, 1) - 1);
        const double sigma2 = rf.sum_e_cv2[k] / (rf.sum_w[k] - rf.SSp) * (1.0 + w * lever);
        swy2 += w * yp * yp;
        sws2 += w * sigma2;
      }
    }
    y[d] = sw > 0 ? swy / sw * p_.norm_out[d] : 0.0;
    if (conf != nullptr) {
      conf[d] =
          sw > 0 ? std::sqrt(std::fabs(sws2 + swy2 - swy * swy / sw)) / sw * p_.norm_out[d] : 1e20;
    }
  }
  return max_w;
}
