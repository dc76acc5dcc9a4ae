/* engine_model.c - equations of the mean-value engine; see engine_model.h and
 * shared/reference/virtual_engine.md for the model and its sources. */
#include <math.h>
#include <string.h>
#include "engine_model.h"

#define P(name) (m->p[EP_##name])
#define U(name) (m->u[IN_##name])
#define PI_ 3.14159265358979323846

static double clampd(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }
static double maxd(double a, double b) { return a > b ? a : b; }
static double mind(double a, double b) { return a < b ? a : b; }

/* Everything one evaluation of the model yields: derivatives and the algebraic signals. */
typedef struct {
    double dx[NX];
    double W_c, W_egr, W_ei, W_f, W_eo, W_t;
    double lambda_o, x_egr, torque, T_em, soi_opt;
} eval_t;

/* ---- delay lines ---------------------------------------------------------------- */

static void line_reset(delay_line_t *d, int len, double value)
{
    int i;
    d->len = len;
    d->head = 0;
    for (i = 0; i <= len; i++) d->buf[i] = value;
}

/* Push the newest value, return the value len samples old. */
static double line_push(delay_line_t *d, double value)
{
    if (d->len == 0) return value;
    d->head = (d->head + 1) % (d->len + 1);
    d->buf[d->head] = value;
    return d->buf[(d->head + 1) % (d->len + 1)];
}

/* ---- clamped inputs --------------------------------------------------------------- */

static double speed_rpm(const engine_t *m) { return clampd(U(n_eng), P(n_eng_min), P(n_eng_max)); }
static double fuel_mg(const engine_t *m) { return clampd(U(m_inj), 0.0, P(m_inj_max)); }
static double soi_deg(const engine_t *m) { return clampd(U(soi), -30.0, 10.0); }

/* Optimum start of injection, moving with speed and load. */
static double soi_optimum(const engine_t *m, double n_e, double m_inj)
{
    return P(soi_opt0) + P(soi_opt_n) * (n_e / 1000.0 - 2.0) + P(soi_opt_m) * (m_inj - 20.0);
}

/* ---- component models ------------------------------------------------------------- */

static double egr_area_fraction(const engine_t *m, double u)
{
    /* the polynomial is held at its peak above the peak position, and never negative */
    double uu = mind(clampd(u, 0.0, 100.0), m->egr_peak_u);
    return maxd(0.0, P(c_egr1) * uu * uu + P(c_egr2) * uu + P(c_egr3));
}

static double vgt_area_fraction(const engine_t *m, double u)
{
    double r = (u - P(c_vgt2)) / P(c_vgt1);
    return maxd(0.0, P(c_f2) + P(c_f1) * sqrt(maxd(0.0, 1.0 - r * r)));
}

static double compressor_flow(const engine_t *m, double w_t, double Pi_c)
{
    /* map polynomials are fitted up to w_t_map_max; beyond it they turn unphysical */
    double w = mind(w_t, P(w_t_map_max));
    double Psi_c = 2.0 * P(c_pa) * P(T_amb) * (pow(Pi_c, m->exp_a) - 1.0)
                   / (P(R_c) * P(R_c) * w_t * w_t);
    double c_Psi1 = maxd(0.0, P(c_wPsi1) * w * w + P(c_wPsi2) * w + P(c_wPsi3));
    double c_Phi1 = maxd(0.1, P(c_wPhi1) * w * w + P(c_wPhi2) * w + P(c_wPhi3));
    double dpsi = Psi_c - P(c_Psi2);
    double Phi_c = sqrt(maxd(0.0, 1.0 - c_Psi1 * dpsi * dpsi) / c_Phi1) + P(c_Phi2);
    double W_c = P(p_amb) * PI_ * P(R_c) * P(R_c) * P(R_c) * w_t * Phi_c / (P(R_a) * P(T_amb));
    return maxd(W_c, 1e-4);
}

static double compressor_power(const engine_t *m, double W_c, double Pi_c)
{
    double chi1 = W_c - P(W_copt);
    double chi2 = pow(Pi_c - 1.0, P(c_pi)) - P(pi_copt);
    double eta_c = P(eta_cmax) - (P(Q_c11) * chi1 * chi1 + 2.0 * P(Q_c12) * chi1 * chi2
                                  + P(Q_c22) * chi2 * chi2);
    eta_c = clampd(eta_c, 0.2, 1.0);
    return W_c * P(c_pa) * P(T_amb) * (pow(Pi_c, m->exp_a) - 1.0) / eta_c;
}

static double turbine_curvature(const engine_t *m, double w_t)
{
    if (w_t < P(w_tlin)) return P(c_mlin) * w_t / P(w_tlin);
    return P(c_m1) * pow(maxd(0.0, w_t - P(c_m2)), P(c_m3));
}

/* Cylinder-out temperature: the Seliger-cycle fixed point (x_r, T_1), iterated from the last
 * solution so that a few iterations suffice; returns T_e. */
static double exhaust_temperature(engine_t *m, double p_im, double p_em, double W_f, double W_eo,
                                  double retard, int iterations)
{
    double Pi_e = p_em / p_im;
    double ga = P(gamma_a);
    double x_r = m->x_r, T_1 = m->T_1, T_e = T_1;
    int k;
    for (k = 0; k < iterations; k++) {
        double q_in = W_f * P(q_HV) * (1.0 - x_r) / W_eo;
        double x_p = 1.0 + q_in * P(x_cv) / (P(c_va) * T_1 * m->rc_ga1);
        double x_v = 1.0 + q_in * (1.0 - P(x_cv))
                     / (P(c_pa) * (q_in * P(x_cv) / P(c_va) + T_1 * m->rc_ga1));
        x_r = pow(Pi_e, 1.0 / ga) * pow(x_p, -1.0 / ga) / (P(r_c) * x_v);
        x_r = clampd(x_r, 0.0, 0.5);
        T_e = P(eta_sc) * pow(Pi_e, 1.0 - 1.0 / ga) * m->rc_1mga * pow(x_p, 1.0 / ga - 1.0)
              * (q_in * ((1.0 - P(x_cv)) / P(c_pa) + P(x_cv) / P(c_va)) + T_1 * m->rc_ga1);
        T_e *= 1.0 + P(soi_T_e) * retard;   /* late injection burns into the expansion */
        T_e = mind(T_e, P(T_e_max));
        T_1 = x_r * T_e + (1.0 - x_r) * P(T_im);
    }
    m->x_r = x_r;
    m->T_1 = T_1;
    return T_e;
}

/* ---- the model -------------------------------------------------------------------- */

static void evaluate(engine_t *m, const double *x, double u_egr_cmd, double u_vgt_cmd,
                     int iterations, eval_t *e)
{
    double n_e = speed_rpm(m), m_inj = fuel_mg(m), soi = soi_deg(m);
    /* guards keep the algebra finite in corners an aggressive test plan can reach */
    double p_im = maxd(x[X_P_IM], 0.2 * P(p_amb));
    double p_em = clampd(x[X_P_EM], 0.5 * P(p_amb), P(p_em_max));
    double XO_im = clampd(x[X_XO_IM], 0.0, P(X_Oc));
    double XO_em = clampd(x[X_XO_EM], 0.0, P(X_Oc));
    double w_t = maxd(x[X_W_T], P(w_t_min));
    double u_egr = P(K_egr) * x[X_U_EGR1] - (P(K_egr) - 1.0) * x[X_U_EGR2];
    double u_vgt = clampd(x[X_U_VGT], 20.0, 100.0);
    double N = n_e / 1000.0;

    /* cylinder */
    double eta_vol = P(c_vol1) * sqrt(p_im) + P(c_vol2) * sqrt(n_e) + P(c_vol3);
    double W_ei = eta_vol * p_im * n_e * P(V_d) / (120.0 * P(R_a) * P(T_im));
    double W_f = 1e-6 * m_inj * n_e * P(n_cyl) / 120.0;
    double W_eo = maxd(W_f + W_ei, 1e-5);
    double lambda_o = W_f > 1e-9 ? W_ei * XO_im / (W_f * P(AFs) * P(X_Oc)) : 10.0;
    double XO_e = (W_ei * XO_im - mind(W_f * P(AFs) * P(X_Oc), W_ei * XO_im)) / W_eo;

    double soi_opt = soi_optimum(m, n_e, m_inj);
    double dsoi = soi - soi_opt;
    double soi_factor = maxd(P(soi_eff_min), 1.0 - P(soi_eff_c) * dsoi * dsoi);
    double W_ig = P(eta_igch) * soi_factor * mind(1.0, lambda_o) * m->cyl_eff
                  * m_inj * 1e-6 * P(q_HV) * P(n_cyl);
    double W_pump = P(V_d) * (p_em - p_im);
    double W_fric = P(V_d) * 1e5 * (P(c_fr1) * N * N + P(c_fr2) * N + P(c_fr3));

    /* exhaust temperature and pipe heat loss */
    double T_e = exhaust_temperature(m, p_im, p_em, W_f, W_eo, maxd(0.0, dsoi), iterations);
    double T_em = P(T_w) + (T_e - P(T_w))
                  * exp(-P(h_tot) * PI_ * P(d_pipe) * P(l_pipe) * P(n_pipe) / (W_eo * P(c_pe)));

    /* EGR valve: no reverse flow when boost exceeds exhaust pressure */
    double Pi_egr = clampd(p_im / p_em, P(Pi_egropt), 1.0);
    double r_egr = (1.0 - Pi_egr) / (1.0 - P(Pi_egropt)) - 1.0;
    double Psi_egr = 1.0 - r_egr * r_egr;
    double W_egr = P(A_egrmax) * egr_area_fraction(m, u_egr) * p_em * Psi_egr / sqrt(T_em * P(R_e));

    /* turbine */
    double Pi_t = mind(P(p_amb) / p_em, 0.9999);
    double W_t = P(A_vgtmax) * p_em * sqrt(1.0 - pow(Pi_t, P(K_t))) * vgt_area_fraction(m, u_vgt)
                 / sqrt(T_em * P(R_e));
    double expansion = 1.0 - pow(Pi_t, m->exp_e);
    double BSR = clampd(P(R_t) * w_t / sqrt(2.0 * P(c_pe) * T_em * expansion), 0.0, 2.0 * P(BSR_opt));
    double dB = BSR - P(BSR_opt);
    double eta_tm = clampd(P(eta_tmmax) - turbine_curvature(m, w_t) * dB * dB, 0.2, 1.0);
    double P_t = eta_tm * W_t * P(c_pe) * T_em * expansion;

    /* compressor */
    double Pi_c = maxd(1.0, p_im / P(p_amb));
    double W_c = compressor_flow(m, w_t, Pi_c);
    double P_c = compressor_power(m, W_c, Pi_c);

    e->dx[X_P_IM] = P(R_a) * P(T_im) * (W_c + W_egr - W_ei) / P(V_im);
    e->dx[X_P_EM] = P(R_e) * T_em * (W_eo - W_t - W_egr) / P(V_em);
    e->dx[X_XO_IM] = P(R_a) * P(T_im) / (p_im * P(V_im))
                     * ((XO_em - XO_im) * W_egr + (P(X_Oc) - XO_im) * W_c);
    e->dx[X_XO_EM] = P(R_e) * T_em / (p_em * P(V_em)) * (XO_e - XO_em) * W_eo;
    e->dx[X_W_T] = (P_t - P_c) / (P(J_t) * w_t);
    e->dx[X_U_EGR1] = (u_egr_cmd - x[X_U_EGR1]) / P(tau_egr1);
    e->dx[X_U_EGR2] = (u_egr_cmd - x[X_U_EGR2]) / P(tau_egr2);
    e->dx[X_U_VGT] = (u_vgt_cmd - x[X_U_VGT]) / P(tau_vgt);

    e->W_c = W_c; e->W_egr = W_egr; e->W_ei = W_ei; e->W_f = W_f; e->W_eo = W_eo; e->W_t = W_t;
    e->lambda_o = mind(lambda_o, 10.0);
    e->x_egr = W_egr / (W_c + W_egr);
    e->torque = (W_ig - W_pump - W_fric) / (4.0 * PI_);
    e->T_em = T_em;
    e->soi_opt = soi_opt;
}

/* Engine-out NOx at the exhaust port [ppm]. */
static double nox_engine_out(const engine_t *m, const double *x, double soi_opt)
{
    double m_inj = fuel_mg(m), N = speed_rpm(m) / 1000.0;
    double XO_im = clampd(x[X_XO_IM], 0.0, P(X_Oc));
    if (m_inj <= 0.0) return 0.0;
    return P(nox_c0) * pow(m_inj / 20.0, P(nox_m_exp)) * pow(N / 2.0, P(nox_n_exp))
           * pow(XO_im / P(X_Oc), P(nox_o2_exp)) * exp(-P(nox_soi) * (soi_deg(m) - soi_opt));
}

/* Engine-out particulate mass rate [g/h]: steep rise towards the smoke limit, and with retard. */
static double pm_engine_out(const engine_t *m, const eval_t *e)
{
    double lam = maxd(e->lambda_o, P(pm_lambda_floor));
    double per_kg = P(pm_base) + P(pm_smoke) * exp(-P(pm_lambda_k) * (lam - P(pm_lambda_lim)));
    return e->W_f * 3600.0 * per_kg * exp(P(pm_soi) * (soi_deg(m) - e->soi_opt));
}

/* Opacity [%] by Beer-Lambert from the PM concentration at the meter's temperature. */
static double opacity_of(const engine_t *m, double pm_gph, double W_eo)
{
    double vol_flow = W_eo * P(R_e) * P(opac_T) / P(p_amb);        /* m3/s */
    double c_pm = (pm_gph / 3600.0) / maxd(vol_flow, 1e-6);        /* g/m3 */
    return 100.0 * (1.0 - exp(-P(opac_k) * P(opac_L) * c_pm));
}

/* ---- air-path loops --------------------------------------------------------------- */

/* PI with conditional integration: the integrator only moves when the command it would give
 * stays inside the actuator range, so it cannot wind up while saturated. */
static double pi_step(double *integ, double ff, double kp_e, double ki_e_dt, double lo, double hi)
{
    double trial = *integ + ki_e_dt;
    double cmd = ff + kp_e + trial;
    if (cmd >= lo && cmd <= hi) {
        *integ = trial;
        return cmd;
    }
    return clampd(ff + kp_e + *integ, lo, hi);
}

static void airpath_loops(engine_t *m, double p_boost_kpa, double egr_rate_pct)
{
    double T = P(t_loop);
    double e_p = U(p_boost_sp) - p_boost_kpa;
    double e_x = U(egr_rate_sp) - egr_rate_pct;
    /* closing the vanes (smaller position) raises boost: the VGT loop acts with negative sign */
    m->vgt_cmd = pi_step(&m->i_vgt, clampd(U(vgt_pos), 20.0, 100.0), -P(kp_vgt) * e_p,
                         -P(ki_vgt) * e_p * T, 20.0, 100.0);
    m->egr_cmd = pi_step(&m->i_egr, clampd(U(egr_pos), 0.0, 100.0), P(kp_egr) * e_x,
                         P(ki_egr) * e_x * T, 0.0, 100.0);
}

static void direct_commands(engine_t *m)
{
    m->egr_cmd = clampd(U(egr_pos), 0.0, 100.0);
    m->vgt_cmd = clampd(U(vgt_pos), 20.0, 100.0);
}

/* ---- noise ------------------------------------------------------------------------ */

static double rng_uniform(engine_t *m)   /* xorshift64*, in (0, 1) */
{
    m->rng ^= m->rng >> 12;
    m->rng ^= m->rng << 25;
    m->rng ^= m->rng >> 27;
    return ((double)((m->rng * 2685821657736338717ULL) >> 11) + 0.5) / 9007199254740992.0;
}

static double rng_normal(engine_t *m)
{
    double u1 = rng_uniform(m), u2 = rng_uniform(m);
    return sqrt(-2.0 * log(u1)) * cos(2.0 * PI_ * u2);
}

static void draw_noise(engine_t *m)
{
    memset(m->noise, 0, sizeof m->noise);
    if (P(noise_on) < 0.5) return;
    m->noise[OUT_tq_brk] = P(sigma_tq) * rng_normal(m);
    m->noise[OUT_p_boost] = P(sigma_p) * rng_normal(m);
    m->noise[OUT_nox] = P(sigma_nox) * rng_normal(m);
    m->noise[OUT_pm] = P(sigma_pm) * rng_normal(m);
    m->noise[OUT_opacity] = P(sigma_opacity) * rng_normal(m);
}

/* ---- public ----------------------------------------------------------------------- */

void engine_set_defaults(engine_t *m)
{
    memcpy(m->p, engine_parameter_defaults, sizeof m->p);
    memcpy(m->u, engine_input_defaults, sizeof m->u);
}

static int substeps_per(const engine_t *m, double dt)
{
    int n = (int)ceil(dt / P(h_max) - 1e-9);
    return n < 1 ? 1 : n;
}

static int delay_samples(double delay, double h) { return (int)floor(delay / h + 0.5); }

int engine_initialize(engine_t *m)
{
    double ga = P(gamma_a);
    int d_egr, d_vgt, d_nox;
    m->rc_1mga = pow(P(r_c), 1.0 - ga);
    m->rc_ga1 = pow(P(r_c), ga - 1.0);
    m->exp_a = 1.0 - 1.0 / ga;
    m->exp_e = 1.0 - 1.0 / P(gamma_e);
    m->cyl_eff = 1.0 - pow(P(r_c), 1.0 - P(gamma_cyl));
    m->egr_peak_u = P(c_egr1) < 0.0 ? -P(c_egr2) / (2.0 * P(c_egr1)) : 100.0;
    m->h = P(h_max);

    d_egr = delay_samples(P(tau_degr), m->h);
    d_vgt = delay_samples(P(tau_dvgt), m->h);
    d_nox = delay_samples(P(nox_delay), m->h);
    if (d_egr >= ACTUATOR_LINE_MAX || d_vgt >= ACTUATOR_LINE_MAX || d_nox >= ANALYSER_LINE_MAX)
        return -1;

    m->i_vgt = m->i_egr = 0.0;
    m->loop_clock = 0.0;
    direct_commands(m);

    m->x[X_P_IM] = P(p_amb);
    m->x[X_P_EM] = 1.05 * P(p_amb);
    m->x[X_XO_IM] = P(X_Oc);
    m->x[X_XO_EM] = P(X_Oc);
    m->x[X_W_T] = 0.1 * P(w_t_map_max);
    m->x[X_U_EGR1] = m->x[X_U_EGR2] = m->egr_cmd;
    m->x[X_U_VGT] = m->vgt_cmd;
    m->x_r = 0.03;
    m->T_1 = P(T_im);
    m->nox_lagged = 0.0;
    m->rng = 0x9E3779B97F4A7C15ULL ^ (uint64_t)(P(noise_seed) < 0 ? -P(noise_seed) : P(noise_seed));
    if (m->rng == 0) m->rng = 1;

    line_reset(&m->egr_line, d_egr, m->egr_cmd);
    line_reset(&m->vgt_line, d_vgt, m->vgt_cmd);
    /* The line is pushed at the start of each substep and the analyser is read at its end,
     * one substep later: a line one sample shorter gives exactly nox(t) = nox_true(t - delay). */
    line_reset(&m->nox_line, d_nox > 0 ? d_nox - 1 : 0, 0.0);
    memset(m->noise, 0, sizeof m->noise);
    engine_update_outputs(m);
    return 0;
}

static void clamp_states(engine_t *m)
{
    m->x[X_P_IM] = clampd(m->x[X_P_IM], 0.2 * P(p_amb), P(p_em_max));
    m->x[X_P_EM] = clampd(m->x[X_P_EM], 0.5 * P(p_amb), P(p_em_max));
    m->x[X_XO_IM] = clampd(m->x[X_XO_IM], 0.0, P(X_Oc));
    m->x[X_XO_EM] = clampd(m->x[X_XO_EM], 0.0, P(X_Oc));
    m->x[X_W_T] = clampd(m->x[X_W_T], P(w_t_min), 1.5 * P(w_t_map_max));
}

/* One RK4 substep with the delayed actuator commands held. */
static void rk4_substep(engine_t *m, double h, double u_egr, double u_vgt, const eval_t *k1)
{
    eval_t k2, k3, k4;
    double xs[NX];
    int i;
    for (i = 0; i < NX; i++) xs[i] = m->x[i] + 0.5 * h * k1->dx[i];
    evaluate(m, xs, u_egr, u_vgt, 2, &k2);
    for (i = 0; i < NX; i++) xs[i] = m->x[i] + 0.5 * h * k2.dx[i];
    evaluate(m, xs, u_egr, u_vgt, 2, &k3);
    for (i = 0; i < NX; i++) xs[i] = m->x[i] + h * k3.dx[i];
    evaluate(m, xs, u_egr, u_vgt, 2, &k4);
    for (i = 0; i < NX; i++)
        m->x[i] += h / 6.0 * (k1->dx[i] + 2.0 * k2.dx[i] + 2.0 * k3.dx[i] + k4.dx[i]);
    clamp_states(m);
}

int engine_step(engine_t *m, double dt)
{
    int n = substeps_per(m, dt), k, i;
    double h = dt / n;
    double lag = P(nox_tau) > 0.0 ? 1.0 - exp(-h / P(nox_tau)) : 1.0;
    for (k = 0; k < n; k++) {
        eval_t k1;
        double u_egr, u_vgt, nox_port;
        /* stage 1 also yields the measured signals the loops and the analyser see now */
        evaluate(m, m->x, m->egr_cmd, m->vgt_cmd, 3, &k1);
        if (P(airpath_mode) >= 0.5) {
            m->loop_clock += h;
            if (m->loop_clock >= P(t_loop) - 1e-9) {
                m->loop_clock = 0.0;
                airpath_loops(m, m->x[X_P_IM] / 1000.0, 100.0 * k1.x_egr);
            }
        } else {
            direct_commands(m);
        }
        u_egr = line_push(&m->egr_line, m->egr_cmd);
        u_vgt = line_push(&m->vgt_line, m->vgt_cmd);
        /* the actuator states follow the delayed commands */
        k1.dx[X_U_EGR1] = (u_egr - m->x[X_U_EGR1]) / P(tau_egr1);
        k1.dx[X_U_EGR2] = (u_egr - m->x[X_U_EGR2]) / P(tau_egr2);
        k1.dx[X_U_VGT] = (u_vgt - m->x[X_U_VGT]) / P(tau_vgt);
        nox_port = nox_engine_out(m, m->x, k1.soi_opt);
        m->nox_lagged += lag * (line_push(&m->nox_line, nox_port) - m->nox_lagged);
        rk4_substep(m, h, u_egr, u_vgt, &k1);
        m->time += h;
    }
    for (i = 0; i < NX; i++)
        if (!isfinite(m->x[i])) return -1;
    draw_noise(m);
    engine_update_outputs(m);
    return 0;
}

void engine_update_outputs(engine_t *m)
{
    eval_t e;
    double saved_x_r = m->x_r, saved_T_1 = m->T_1;
    double pm, nox_true;
    evaluate(m, m->x, m->egr_cmd, m->vgt_cmd, 3, &e);
    /* outputs must not disturb the fixed point the integration carries */
    m->x_r = saved_x_r;
    m->T_1 = saved_T_1;
    pm = pm_engine_out(m, &e);
    nox_true = nox_engine_out(m, m->x, e.soi_opt);

    m->y[OUT_tq_brk] = e.torque + m->noise[OUT_tq_brk];
    m->y[OUT_p_boost] = m->x[X_P_IM] / 1000.0 + m->noise[OUT_p_boost];
    m->y[OUT_egr_rate] = 100.0 * e.x_egr;
    m->y[OUT_lambda_o] = e.lambda_o;
    m->y[OUT_nox] = maxd(0.0, m->nox_lagged + m->noise[OUT_nox]);
    m->y[OUT_nox_true] = nox_true;
    m->y[OUT_pm] = maxd(0.0, pm + m->noise[OUT_pm]);
    m->y[OUT_opacity] = clampd(opacity_of(m, pm, e.W_eo) + m->noise[OUT_opacity], 0.0, 100.0);
    m->y[OUT_mf_fuel] = e.W_f * 1000.0;
    m->y[OUT_p_exh] = m->x[X_P_EM] / 1000.0;
    m->y[OUT_w_tc] = m->x[X_W_T];
    m->y[OUT_t_exh] = e.T_em;
    m->y[OUT_x_o2_im] = m->x[X_XO_IM];
    m->y[OUT_egr_pos_act] = m->egr_cmd;
    m->y[OUT_vgt_pos_act] = m->vgt_cmd;
    m->y[OUT_w_air] = e.W_c;
    m->y[OUT_w_egr] = e.W_egr;
}
