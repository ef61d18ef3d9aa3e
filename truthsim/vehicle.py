"""Full-vehicle truth simulator: front-based AWD SUV, converter + 6AT, propshaft clutch pack.

Integration: fixed step (default 1 ms) linearly-implicit/semi-implicit Euler.
  * rotational subsystem (engine, front carrier, front diff mode, rear carrier, rear diff mode):
    (M - dt K) dw = dt Q with K the Jacobian of the stiff friction elements only (lock-up clutch,
    clutch pack, brakes); everything else explicit;
  * body (vx, vy, yaw rate) explicit from the start-of-step forces;
  * tyre deflections (transient slip, contact-point model) updated with the new speeds and an
    implicit decay term, so that the tyre stays well posed down to standstill.
Inputs (driver, AWD command) and the TCU are sampled every 10 ms and held (zero-order hold).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from .params import Params
from .powertrain import Converter, EngineMap, mean_friction_radius, pack_capacity, smoothstep
from .tyre import TyreModel

G = 9.81
WHEELS = ("fl", "fr", "rl", "rr")


@dataclass
class State:
    """Named states of the truth (no positional vectors)."""

    t: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    yaw_rate: float = 0.0
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    w_engine: float = 78.0
    w_carrier_front: float = 0.0  # mean front wheel speed (front diff carrier)
    w_diff_front: float = 0.0  # half the right-minus-left front wheel speed
    w_carrier_rear: float = 0.0
    w_diff_rear: float = 0.0
    defl_long: dict = field(default_factory=lambda: dict.fromkeys(WHEELS, 0.0))  # m
    defl_lat: dict = field(default_factory=lambda: dict.fromkeys(WHEELS, 0.0))  # m
    awd_pressure: float = 0.0
    lockup_capacity: float = 0.0
    lockup_time: float = 0.0
    lockup_cmd: bool = False
    idle_integral: float = 0.0
    fuel_cut: bool = False
    ax: float = 0.0  # last kinematic accelerations (for the quasi-static load transfer)
    ay: float = 0.0
    # TCU / shift
    gear: int = 1  # engaged gear (kinematic origin of a shift)
    gear_target: int = 1
    shift_phase: str = "none"  # none | torque | inertia | torque_after
    shift_phase_time: float = 0.0
    last_shift_end: float = -1e9


def solve_dense(b: list, A: list) -> list:
    """Gaussian elimination with partial pivoting (small dense system, pure Python)."""
    n = len(b)
    for c in range(n):
        piv = max(range(c, n), key=lambda r: abs(A[r][c]))
        if piv != c:
            A[c], A[piv] = A[piv], A[c]
            b[c], b[piv] = b[piv], b[c]
        inv = 1.0 / A[c][c]
        for r in range(c + 1, n):
            f = A[r][c] * inv
            if f != 0.0:
                row_r, row_c = A[r], A[c]
                for k in range(c, n):
                    row_r[k] -= f * row_c[k]
                b[r] -= f * b[c]
    out = [0.0] * n
    for c in range(n - 1, -1, -1):
        acc = b[c]
        row = A[c]
        for k in range(c + 1, n):
            acc -= row[k] * out[k]
        out[c] = acc / row[c]
    return out


class TruthSim:
    def __init__(self, p: Params, dt: float = 1e-3):
        self.p = p
        self.dt = dt
        b, w, tr, dl, cp, e = p.body, p.wheels, p.transmission, p.driveline, p.coupling, p.effects
        self.m = b.mass
        self.a = b.cg_to_front_axle
        self.b = b.wheelbase - b.cg_to_front_axle
        self.pos = {
            "fl": (self.a, b.track_front / 2),
            "fr": (self.a, -b.track_front / 2),
            "rl": (-self.b, b.track_rear / 2),
            "rr": (-self.b, -b.track_rear / 2),
        }
        self.radius = dict.fromkeys(WHEELS, w.radius)
        x = p.extras
        if x.deflated_wheel:
            self.radius[x.deflated_wheel] = w.radius - x.deflated_radius_drop
        fzf = self.m * G * self.b / b.wheelbase / 2
        fzr = self.m * G * self.a / b.wheelbase / 2
        self.tyre = TyreModel(p, {"fl": fzf, "fr": fzf, "rl": fzr, "rr": fzr})
        if x.deflated_wheel:
            self.tyre.stiff_factor[x.deflated_wheel] = x.deflated_stiffness_factor
        self.engine_map = EngineMap(p.engine)
        self.conv = Converter(p.converter, e.converter_capacity_scale, x.converter_taper, x.converter_reverse_k)
        self.t_full_max = max(self.engine_map.rows[-1])
        self.lockup_max = 2.0 * self.t_full_max
        self.ratios = [g * dl.final_drive_ratio for g in tr.gear_ratios]
        self.r_m = mean_friction_radius(cp.outer_diameter, cp.inner_diameter)
        self.sig_x = max(e.relaxation_length_long, 0.02)
        self.sig_y = max(e.relaxation_length_lat, 0.02)
        n_dead = int(round(e.lag_dead_time / dt))
        self.dead_buf: deque = deque([0.0] * (n_dead + 1), maxlen=n_dead + 1)
        self.lag_alpha = 1.0 if e.lag_time_constant <= 0 else 1.0 - math.exp(-dt / e.lag_time_constant)
        self.v_low = 3.0  # m/s, below which the tyre low-speed damping fades in
        self.ledger: dict | None = None
        self.neutral = False  # test hook: gearbox output disconnected (coast-down checks)
        self.last: dict = {}

    # ------------------------------------------------------------------ helpers
    def wheel_speeds(self, s: State) -> dict:
        return {
            "fl": s.w_carrier_front - s.w_diff_front,
            "fr": s.w_carrier_front + s.w_diff_front,
            "rl": s.w_carrier_rear - s.w_diff_rear,
            "rr": s.w_carrier_rear + s.w_diff_rear,
        }

    def steer_angles(self, steer: float) -> dict:
        d = 0.5 * self.p.extras.ackermann * steer * steer * self.p.body.track_front / self.p.body.wheelbase
        return {"fl": steer + d, "fr": steer - d, "rl": 0.0, "rr": 0.0}

    def wheel_velocities(self, s: State, delta: dict) -> dict:
        out = {}
        for n in WHEELS:
            xi, yi = self.pos[n]
            vxw = s.vx - s.yaw_rate * yi
            vyw = s.vy + s.yaw_rate * xi
            c, sn = math.cos(delta[n]), math.sin(delta[n])
            out[n] = (vxw * c + vyw * sn, -vxw * sn + vyw * c)
        return out

    def shift_ratios(self, s: State) -> tuple[float, float, float, float, float, float]:
        """(N_speed, N_torque, dN_speed/dt, inertia, efficiency, engine torque factor)."""
        tr = self.p.transmission
        e = self.p.effects
        g0, g1 = s.gear, s.gear_target
        n0, n1 = self.ratios[g0 - 1], self.ratios[g1 - 1]
        i0, i1 = tr.gear_inertias[g0 - 1], tr.gear_inertias[g1 - 1]
        eta = tr.gear_efficiencies[g1 - 1]
        ph = s.shift_phase
        if ph == "none":
            return n0, n0, 0.0, i0, eta, 1.0
        ttp = self.p.extras.torque_phase_time
        tip = max(e.shift_time, 1e-3)
        up = g1 > g0
        if ph == "torque":
            f = min(s.shift_phase_time / ttp, 1.0)
            return n0, n0 + (n1 - n0) * f, 0.0, i0, eta, 1.0
        if ph == "inertia":
            tau = min(s.shift_phase_time / tip, 1.0)
            f = 0.5 - 0.5 * math.cos(math.pi * tau)
            ndot = (n1 - n0) * 0.5 * math.pi * math.sin(math.pi * tau) / tip
            ns = n0 + (n1 - n0) * f
            nt = n1 if up else n0
            dip = 1.0 - e.torque_dip * math.sin(math.pi * tau) if up else 1.0
            return ns, nt, ndot, i0 + (i1 - i0) * f, eta, dip
        # torque phase after the inertia phase (downshifts)
        f = min(s.shift_phase_time / ttp, 1.0)
        return n1, n0 + (n1 - n0) * f, 0.0, i1, eta, 1.0

    # ------------------------------------------------------------------ TCU (10 ms)
    def tcu(self, s: State, throttle: float) -> None:
        tr = self.p.transmission
        cv = self.p.converter
        v_out = s.w_carrier_front * self.p.wheels.radius
        th = min(max(throttle, 0.0), 1.0)
        if s.shift_phase == "none" and s.t - s.last_shift_end >= tr.min_time_between_shifts:
            g = s.gear
            lo, hi = tr.upshift_speed_low_throttle, tr.upshift_speed_full_throttle
            if g < len(self.ratios) and v_out > lo[g - 1] + th * (hi[g - 1] - lo[g - 1]):
                self._start_shift(s, g + 1)
            elif g > 1 and v_out < lo[g - 2] + th * (hi[g - 2] - lo[g - 2]) - tr.downshift_hysteresis:
                self._start_shift(s, g - 1)
        ns = self.ratios[s.gear - 1]
        wt = ns * s.w_carrier_front
        if s.shift_phase != "none" or wt < cv.lockup_speed - 20.0 or s.gear < cv.lockup_gear:
            s.lockup_cmd = False
        elif wt > cv.lockup_speed:
            s.lockup_cmd = True

    def _start_shift(self, s: State, target: int) -> None:
        s.gear_target = target
        s.shift_phase = "torque" if target > s.gear else "inertia"
        s.shift_phase_time = 0.0
        s.lockup_cmd = False

    def _advance_shift(self, s: State, dt: float) -> None:
        if s.shift_phase == "none":
            return
        s.shift_phase_time += dt
        ttp = self.p.extras.torque_phase_time
        tip = max(self.p.effects.shift_time, 1e-3)
        up = s.gear_target > s.gear
        if s.shift_phase == "torque" and s.shift_phase_time >= ttp:
            s.shift_phase, s.shift_phase_time = "inertia", 0.0
        elif s.shift_phase == "inertia" and s.shift_phase_time >= tip:
            if up:
                self._end_shift(s)
            else:
                s.shift_phase, s.shift_phase_time = "torque_after", 0.0
        elif s.shift_phase == "torque_after" and s.shift_phase_time >= ttp:
            self._end_shift(s)

    def _end_shift(self, s: State) -> None:
        s.gear = s.gear_target
        s.shift_phase = "none"
        s.shift_phase_time = 0.0
        s.last_shift_end = s.t

    # ------------------------------------------------------------------ one step
    def step(self, s: State, throttle: float, brake: float, steer: float, p_cmd: float) -> None:
        p, dt, m = self.p, self.dt, self.m
        e, x, bd = p.effects, p.extras, p.body
        J = p.wheels.inertia
        R = p.coupling.rear_drive_ratio
        led = self.ledger

        # --- hydraulics: dead time then first-order lag
        self.dead_buf.append(p_cmd)
        p_del = self.dead_buf[0]
        s.awd_pressure += self.lag_alpha * (p_del - s.awd_pressure)
        s.awd_pressure = min(max(s.awd_pressure, 0.0), p.coupling.max_pressure)
        cap = pack_capacity(s.awd_pressure, p.coupling, e.spring_preload)

        # --- kinematics
        w = self.wheel_speeds(s)
        delta = self.steer_angles(steer)
        vel = self.wheel_velocities(s, delta)

        # --- quasi-static loads
        th = e.grade_angle
        cth, sth = math.cos(th), math.sin(th)
        L = bd.wheelbase
        fz_f = (m * G * cth * self.b - bd.cg_height * (m * s.ax + m * G * sth)) / L
        fz_r = m * G * cth - fz_f
        dff = bd.roll_stiffness_share_front * m * s.ay * bd.cg_height / bd.track_front
        dfr = (1.0 - bd.roll_stiffness_share_front) * m * s.ay * bd.cg_height / bd.track_rear
        fz = {
            "fl": max(fz_f / 2 - dff, 0.0),
            "fr": max(fz_f / 2 + dff, 0.0),
            "rl": max(fz_r / 2 - dfr, 0.0),
            "rr": max(fz_r / 2 + dfr, 0.0),
        }

        # --- tyres
        fxw, fyw, t_wh, rr_t = {}, {}, {}, {}
        fx_sum = fy_sum = mz = 0.0
        zeta = p.tire.low_speed_damping_ratio
        f_rr = e.rolling_coefficient if e.rolling_enabled else 0.0
        for n in WHEELS:
            vl, vt = vel[n]
            r_i = self.radius[n]
            kap = s.defl_long[n] / self.sig_x
            alp = math.atan(s.defl_lat[n] / self.sig_y)
            fx, fy = self.tyre.forces(n, kap, alp, fz[n])
            fade = max(0.0, 1.0 - abs(vl) / self.v_low)
            if fade > 0.0 and fz[n] > 0.0:
                kx = self.tyre.slip_stiffness(n, fz[n]) / self.sig_x
                ky = self.tyre.cornering_stiffness(n, fz[n]) / self.sig_y
                fx += fade * 2 * zeta * math.sqrt(kx * J / r_i**2) * (w[n] * r_i - vl)
                fy -= fade * 2 * zeta * math.sqrt(ky * m / 4) * vt
            fxw[n], fyw[n] = fx, fy
            rr_t[n] = f_rr * fz[n] * r_i * math.tanh(w[n] * r_i / 0.1)
            t_wh[n] = -r_i * fx - rr_t[n]
            c, sn = math.cos(delta[n]), math.sin(delta[n])
            fxb = fx * c - fy * sn
            fyb = fx * sn + fy * c
            xi, yi = self.pos[n]
            fx_sum += fxb
            fy_sum += fyb
            mz += xi * fyb - yi * fxb

        # --- body forces
        f_aero = 0.5 * e.air_density * e.drag_coefficient * e.frontal_area * s.vx * abs(s.vx) if e.aero_enabled else 0.0
        f_grade = m * G * sth
        fx_tot = fx_sum - f_aero - f_grade
        fy_tot = fy_sum + x.side_wind_force
        mz_tot = mz + x.side_wind_force * x.side_wind_arm
        ax_k = fx_tot / m
        ay_k = fy_tot / m

        # --- powertrain
        ns, nt, ndot, i_t, eta, dip = self.shift_ratios(s)
        we, cf, df, cr, dr = s.w_engine, s.w_carrier_front, s.w_diff_front, s.w_carrier_rear, s.w_diff_rear
        wt = ns * cf
        # engine torque with idle governor (PI, limited) and rev limiter (fuel cut)
        eng = p.engine
        if we > eng.max_speed:
            s.fuel_cut = True
        elif we < eng.max_speed - 15.0:
            s.fuel_cut = False
        t_map = self.engine_map.torque(we, 0.0 if s.fuel_cut else throttle)
        err = eng.idle_speed - we
        s.idle_integral = min(max(s.idle_integral + err * dt, 0.0), 40.0 / x.idle_ki)
        t_full = self.engine_map.torque(we, 1.0)
        t_idle = min(max(x.idle_kp * err + x.idle_ki * s.idle_integral, 0.0), max(t_full - t_map, 0.0))
        t_eng = t_map + (0.0 if s.fuel_cut else t_idle)
        if t_eng > 0.0:
            t_eng *= dip
        tp, tt = self.conv.torques(we, wt)
        # lock-up clutch
        if s.lockup_cmd:
            s.lockup_time += dt
            s.lockup_capacity = max(
                s.lockup_capacity, self.lockup_max * smoothstep(s.lockup_time / p.converter.lockup_ramp_time)
            )
        else:
            s.lockup_time = 0.0
            s.lockup_capacity = max(0.0, s.lockup_capacity - self.lockup_max * dt / 0.05)
        th_lu = math.tanh((we - wt) / x.lockup_w0)
        t_lu = s.lockup_capacity * th_lu
        k_lu = s.lockup_capacity / x.lockup_w0 * (1.0 - th_lu * th_lu)
        t_turb = tt + t_lu
        eta_eff = eta if t_turb >= 0.0 else 1.0 / eta
        # clutch pack
        th_c = math.tanh(R * (cf - cr) / x.coupling_w0)
        t_pack = cap * th_c
        k_c = R * cap / x.coupling_w0 * (1.0 - th_c * th_c)
        # brakes
        tb, kb = {}, {}
        for n in WHEELS:
            bmax = p.wheels.brake_torque_max_front if n[0] == "f" else p.wheels.brake_torque_max_rear
            bt = brake * bmax
            thb = math.tanh(w[n] / x.brake_w0)
            tb[n] = -bt * thb
            kb[n] = bt / x.brake_w0 * (1.0 - thb * thb)
        t_rd = -(x.rear_drag_c0 * math.tanh(cr / 0.5) + x.rear_drag_c1 * cr)

        # generalised forces on (engine, cf, df, cr, dr)
        gN = 0.0 if self.neutral else eta_eff * nt
        q_e = t_eng - tp - t_lu
        q_cf = gN * (t_turb - i_t * ndot * cf) - R * t_pack + t_wh["fl"] + t_wh["fr"] + tb["fl"] + tb["fr"]
        q_df = t_wh["fr"] + tb["fr"] - t_wh["fl"] - tb["fl"]
        q_cr = R * t_pack + t_wh["rl"] + t_wh["rr"] + tb["rl"] + tb["rr"] + t_rd
        q_dr = t_wh["rr"] + tb["rr"] - t_wh["rl"] - tb["rl"]
        Jd = p.driveline
        # A = M - dt K (M diagonal, K Jacobian of the stiff friction elements)
        A = [[0.0] * 5 for _ in range(5)]
        A[0][0] = p.engine.inertia
        A[1][1] = 2 * J + Jd.diff_inertia_front + gN * ns * i_t
        A[2][2] = 2 * J
        A[3][3] = 2 * J + Jd.diff_inertia_rear
        A[4][4] = 2 * J
        # lock-up (engine <-> turbine = ns * cf)
        A[0][0] += dt * k_lu
        A[0][1] -= dt * k_lu * ns
        A[1][0] -= dt * gN * k_lu
        A[1][1] += dt * gN * k_lu * ns
        # clutch pack (cf <-> cr)
        A[1][1] += dt * R * k_c
        A[1][3] -= dt * R * k_c
        A[3][1] -= dt * R * k_c
        A[3][3] += dt * R * k_c
        # brakes (front: cf, df; rear: cr, dr)
        for ic, idf, l_, r_ in ((1, 2, "fl", "fr"), (3, 4, "rl", "rr")):
            kl, kr = kb[l_], kb[r_]
            A[ic][ic] += dt * (kl + kr)
            A[ic][idf] -= dt * (kl - kr)
            A[idf][ic] -= dt * (kl - kr)
            A[idf][idf] += dt * (kl + kr)
        dw = solve_dense([q_e * dt, q_cf * dt, q_df * dt, q_cr * dt, q_dr * dt], A)

        # --- update rotational states
        we_n, cf_n, df_n, cr_n, dr_n = we + dw[0], cf + dw[1], df + dw[2], cr + dw[3], dr + dw[4]
        s.w_engine, s.w_carrier_front, s.w_diff_front, s.w_carrier_rear, s.w_diff_rear = we_n, cf_n, df_n, cr_n, dr_n

        # --- body update
        vx0, vy0, r0 = s.vx, s.vy, s.yaw_rate
        s.vx = vx0 + dt * (ax_k + r0 * vy0)
        s.vy = vy0 + dt * (ay_k - r0 * vx0)
        s.yaw_rate = r0 + dt * mz_tot / bd.yaw_inertia
        s.ax, s.ay = ax_k, ay_k
        cy, sy = math.cos(s.yaw), math.sin(s.yaw)
        s.x += dt * (s.vx * cy - s.vy * sy)
        s.y += dt * (s.vx * sy + s.vy * cy)
        s.yaw += dt * s.yaw_rate

        # --- tyre deflections with the new speeds (implicit decay)
        w_new = self.wheel_speeds(s)
        vel_new = self.wheel_velocities(s, delta)
        for n in WHEELS:
            vl, vt = vel_new[n]
            av = abs(vl)
            s.defl_long[n] = (s.defl_long[n] + dt * (w_new[n] * self.radius[n] - vl)) / (1.0 + dt * av / self.sig_x)
            s.defl_lat[n] = (s.defl_lat[n] - dt * vt) / (1.0 + dt * av / self.sig_y)

        # --- shift progress, time
        s.t += dt
        self._advance_shift(s, dt)

        # --- outputs of this step
        t_pack_end = t_pack + k_c * (dw[1] - dw[3])
        t_lu_e = t_lu + k_lu * (dw[0] - ns * dw[1])
        t_out = gN * (tt + t_lu_e - i_t * (ns * dw[1] / dt + ndot * cf))
        self.last = {
            "t_eng": t_eng,
            "t_pack": t_pack_end,
            "capacity": cap,
            "t_front": t_out - R * t_pack_end,
            "t_rear": R * t_pack_end,
            "fz": fz,
            "fx": fxw,
            "fy": fyw,
            "ax": ax_k,
            "ay": ay_k,
            "slip_speed": cf_n - cr_n,
        }

        if led is not None:
            wm = {n: 0.5 * (w[n] + w_new[n]) for n in WHEELS}
            we_m, cf_m, cr_m = 0.5 * (we + we_n), 0.5 * (cf + cf_n), 0.5 * (cr + cr_n)
            ns_n = self.shift_ratios(s)[0]
            wt_n = ns_n * cf_n
            wt_m = 0.5 * (wt + wt_n)
            t_turb_e = tt + t_lu_e
            # gearbox: clutch-side torque after the turbine/gear inertia, then mesh with efficiency
            t_cl = t_turb_e - i_t * (ns * dw[1] / dt + ndot * cf)
            led["engine_work"] += dt * t_eng * we_m
            led["converter"] += dt * (tp * we_m - tt * wt_m)
            led["lockup"] += dt * t_lu_e * (we_m - wt_m)
            led["shift_clutch"] += dt * t_cl * (wt_m - nt * cf_m)
            led["gear_mesh"] += dt * t_cl * nt * cf_m * (1.0 - (gN / nt if nt else 0.0))
            led["pack"] += dt * t_pack_end * R * (cf_m - cr_m)
            wk = dict(zip(WHEELS, (dw[1] - dw[2], dw[1] + dw[2], dw[3] - dw[4], dw[3] + dw[4]), strict=True))
            for n in WHEELS:
                tb_e = tb[n] - kb[n] * wk[n]
                led["brakes"] += -dt * tb_e * wm[n]
                led["rolling"] += dt * rr_t[n] * wm[n]
                vlm = 0.5 * (vel[n][0] + vel_new[n][0])
                vtm = 0.5 * (vel[n][1] + vel_new[n][1])
                led["tyre"] += dt * (fxw[n] * (self.radius[n] * wm[n] - vlm) - fyw[n] * vtm)
            vxm, vym, rm = 0.5 * (vx0 + s.vx), 0.5 * (vy0 + s.vy), 0.5 * (r0 + s.yaw_rate)
            led["aero"] += dt * f_aero * vxm
            led["grade"] += dt * f_grade * vxm
            led["rear_drag"] += -dt * t_rd * cr_m
            led["wind_work"] += dt * (x.side_wind_force * vym + x.side_wind_force * x.side_wind_arm * rm)

    # ------------------------------------------------------------------ energies
    def kinetic_energy(self, s: State) -> float:
        p = self.p
        w = self.wheel_speeds(s)
        ns, _, _, i_t, _, _ = self.shift_ratios(s)
        wt = ns * s.w_carrier_front
        return (
            0.5 * self.m * (s.vx**2 + s.vy**2)
            + 0.5 * p.body.yaw_inertia * s.yaw_rate**2
            + 0.5 * p.wheels.inertia * sum(v * v for v in w.values())
            + 0.5 * p.engine.inertia * s.w_engine**2
            + 0.5 * i_t * wt * wt
            + 0.5 * p.driveline.diff_inertia_front * s.w_carrier_front**2
            + 0.5 * p.driveline.diff_inertia_rear * s.w_carrier_rear**2
        )

    def start_ledger(self) -> None:
        keys = "engine_work converter lockup shift_clutch gear_mesh pack brakes rolling tyre aero grade rear_drag"
        keys = (keys + " wind_work").split()
        self.ledger = dict.fromkeys(keys, 0.0)

    # ------------------------------------------------------------------ initial states
    def initial_state(self, v0: float = 0.0, gear: int = 1, p_awd: float = 0.0, t0: float = 0.0) -> State:
        p = self.p
        s = State(t=t0, vx=v0)
        s.gear = s.gear_target = gear
        s.last_shift_end = t0
        w_front = v0 / p.wheels.radius
        s.w_carrier_front = w_front
        s.w_carrier_rear = w_front
        wt = self.ratios[gear - 1] * w_front
        cv = p.converter
        if gear >= cv.lockup_gear and wt > cv.lockup_speed:
            s.lockup_cmd = True
            s.lockup_capacity = self.lockup_max
            s.lockup_time = cv.lockup_ramp_time
            s.w_engine = wt
        else:
            s.w_engine = max(p.engine.idle_speed, wt / 0.9)
        s.awd_pressure = p_awd
        self.dead_buf.extend([p_awd] * self.dead_buf.maxlen)
        return s
