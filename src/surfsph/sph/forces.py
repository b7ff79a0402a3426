"""Particle interactions: SPS strain, momentum and continuity, boundary forces, Shepard filter.

methods.md §3-6 (Monaghan 1994; Dalrymple & Rogers 2006; Monaghan & Kajtar 2009; Fourtakas et
al. 2019).  Every kernel is a parallel loop over fluid particles a that gathers from a's Verlet
list, so each particle's sums run in a fixed order: results are independent of the thread count
and bitwise reproducible.  Vector components are explicit scalars (x, y, z) with y ≡ 0 in 2D,
where positions are (x, z); the last column of every array is vertical.

The SPS stress is computed in a pass before the forces (GPUSPH form, methods.md §5), from the
same state the forces see.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .kernels import wendland, wendland_gradient_factor, wendland_shape

# indices into the 6-component symmetric tensor storage (n, 6)
XX, XY, XZ, YY, YZ, ZZ = 0, 1, 2, 3, 4, 5


@njit(cache=True, inline="always")
def _components(arr, i, dim):
    """(x, y, z) of row i of an (n, d) array; y = 0 in 2D."""
    if dim == 3:
        return arr[i, 0], arr[i, 1], arr[i, 2]
    return arr[i, 0], 0.0, arr[i, 1]


@njit(cache=True, parallel=True)
def equation_of_state(density, reference_density, stiffness_b, gamma, pressure):
    """Tait pressure P = B[(ρ/ρ0)^γ − 1] for every particle (methods.md §2)."""
    for i in prange(density.size):
        pressure[i] = stiffness_b * ((density[i] / reference_density) ** gamma - 1.0)


@njit(cache=True, parallel=True)
def sps_stress(positions, velocities, densities, masses, nbr_start, nbr_index, smoothing_length,
               normalisation, smagorinsky_constant, isotropic_constant, filter_width, stress_over_rho2,
               eddy_viscosity):
    """Sub-particle-scale stress τ/ρ² per particle (Dalrymple & Rogers 2006, as coded in GPUSPH).

    (∂u_i/∂x_j)_a = −Σ_b V_b (v_a − v_b)_i (∇_a W_ab)_j,  S_ij = ½(∂_j u_i + ∂_i u_j),
    |S| = (2 S_ij S_ij)^½,  ν_t = (Cs Δ)² |S|,
    τ_ij/ρ = 2 ν_t S_ij − (2/3) ν_t S_kk δ_ij − (2/3) C_I Δ² |S|² δ_ij      (methods.md §5).
    Writes ``stress_over_rho2`` (n, 6: xx xy xz yy yz zz) = (τ/ρ)/ρ and ``eddy_viscosity`` ν_t.
    """
    n, dim = positions.shape
    h = smoothing_length
    support2 = 4.0 * h * h
    cs_delta2 = (smagorinsky_constant * filter_width) ** 2
    ci_delta2 = isotropic_constant * filter_width * filter_width
    for a in prange(n):
        xa, ya, za = _components(positions, a, dim)
        ua, va, wa = _components(velocities, a, dim)
        gxx = gxy = gxz = gyx = gyy = gyz = gzx = gzy = gzz = 0.0
        for k in range(nbr_start[a], nbr_start[a + 1]):
            b = nbr_index[k]
            xb, yb, zb = _components(positions, b, dim)
            rx = xa - xb
            ry = ya - yb
            rz = za - zb
            r2 = rx * rx + ry * ry + rz * rz
            if r2 >= support2:
                continue
            f = wendland_gradient_factor(math.sqrt(r2), h, normalisation)
            ub, vb, wb = _components(velocities, b, dim)
            vol = masses[b] / densities[b]
            du = -(ua - ub) * vol * f
            dv = -(va - vb) * vol * f
            dw = -(wa - wb) * vol * f
            gxx += du * rx
            gxy += du * ry
            gxz += du * rz
            gyx += dv * rx
            gyy += dv * ry
            gyz += dv * rz
            gzx += dw * rx
            gzy += dw * ry
            gzz += dw * rz
        sxx = gxx
        syy = gyy
        szz = gzz
        sxy = 0.5 * (gxy + gyx)
        sxz = 0.5 * (gxz + gzx)
        syz = 0.5 * (gyz + gzy)
        s2 = sxx * sxx + syy * syy + szz * szz + 2.0 * (sxy * sxy + sxz * sxz + syz * syz)
        smag = math.sqrt(2.0 * s2)
        nu_t = cs_delta2 * smag
        trace = sxx + syy + szz
        iso = (2.0 / 3.0) * nu_t * trace + (2.0 / 3.0) * ci_delta2 * smag * smag
        inv_rho = 1.0 / densities[a]
        stress_over_rho2[a, XX] = (2.0 * nu_t * sxx - iso) * inv_rho
        stress_over_rho2[a, YY] = (2.0 * nu_t * syy - iso) * inv_rho if dim == 3 else 0.0
        stress_over_rho2[a, ZZ] = (2.0 * nu_t * szz - iso) * inv_rho
        stress_over_rho2[a, XY] = 2.0 * nu_t * sxy * inv_rho
        stress_over_rho2[a, XZ] = 2.0 * nu_t * sxz * inv_rho
        stress_over_rho2[a, YZ] = 2.0 * nu_t * syz * inv_rho
        eddy_viscosity[a] = nu_t


@njit(cache=True, inline="always")
def _boundary_force(xa, ya, za, bpos, k, dim, h, support2, coefficient):
    """Monaghan & Kajtar (2009) repulsive force per unit mass on fluid a from boundary particle k.

    f_ak = (K/β) (r_ak / r_ak²) Φ(r_ak/h) · 2 m_k/(m_a + m_k), with m_k = m_a so the mass factor is 1
    (seed eq. 3; methods.md §4).  ``coefficient`` = K/β.
    """
    xk, yk, zk = _components(bpos, k, dim)
    rx = xa - xk
    ry = ya - yk
    rz = za - zk
    r2 = rx * rx + ry * ry + rz * rz
    if r2 >= support2 or r2 == 0.0:
        return 0.0, 0.0, 0.0
    s = coefficient * wendland_shape(math.sqrt(r2) / h) / r2
    return s * rx, s * ry, s * rz


@njit(cache=True, parallel=True)
def interactions(positions, velocities, densities, masses, pressures, stress_over_rho2,
                 nbr_start, nbr_index,
                 fixed_boundary_positions, fixed_start, fixed_index,
                 moving_boundary_positions, moving_start, moving_index,
                 smoothing_length, normalisation, reference_density, reference_sound_speed, gamma,
                 stiffness_b, laminar_viscosity, use_sps, artificial_viscosity_alpha,
                 delta_sph_coefficient, gravity, boundary_scale, boundary_uniform_depth,
                 still_water_level, boundary_depth_floor,
                 acceleration, density_rate, max_mu):
    """Momentum and continuity for every fluid particle (methods.md §3-4).

    dρ_a/dt = Σ_b m_b v_ab·∇_a W_ab  [+ δ-SPH: 2δ h c0 Σ_b V_b (ρ_b − ρ_a − ρ^H_ab)(r_ba·∇_a W_ab)/(r² + η²)]
    dv_a/dt = −Σ_b m_b (P_a/ρ_a² + P_b/ρ_b²) ∇_a W_ab
              + Σ_b m_b 4ν0 (r_ab·∇_a W_ab) v_ab / ((ρ_a + ρ_b)(r² + η²))
              + Σ_b m_b (τ_a/ρ_a² + τ_b/ρ_b²)·∇_a W_ab   [+ Monaghan Π_ab when α > 0]
              + Σ_k f_ak + g,     η² = 0.01 h².
    Boundary force scale K/β = boundary_scale · D with boundary_scale = k_MK g/β and D the scene's
    depth (``boundary_uniform_depth`` > 0: the seed's k = gD) or, when it is 0, the fluid particle's
    own still-water depth max(SWL − z_a, floor): one K for all of a's boundary neighbours, so each
    wall pushes normal to itself while balancing the hydrostatic deficit at every depth.
    ρ^H_ab = ρ0[(1 + ρ0 g z_ab / B)^(1/γ) − 1] (Fourtakas et al. 2019 hydrostatic correction).
    Also returns, per particle, max_b |μ_ab| = h|v_ab·r_ab|/(r² + η²) for the time step.
    """
    n, dim = positions.shape
    h = smoothing_length
    support2 = 4.0 * h * h
    eta2 = 0.01 * h * h
    delta_factor = 2.0 * delta_sph_coefficient * h * reference_sound_speed
    inv_gamma = 1.0 / gamma
    half_gm1 = 0.5 * (gamma - 1.0)
    for a in prange(n):
        xa, ya, za = _components(positions, a, dim)
        ua, va, wa = _components(velocities, a, dim)
        rho_a = densities[a]
        pa_term = pressures[a] / (rho_a * rho_a)
        c_a = reference_sound_speed * (rho_a / reference_density) ** half_gm1
        txx = stress_over_rho2[a, XX]
        txy = stress_over_rho2[a, XY]
        txz = stress_over_rho2[a, XZ]
        tyy = stress_over_rho2[a, YY]
        tyz = stress_over_rho2[a, YZ]
        tzz = stress_over_rho2[a, ZZ]
        ax = 0.0
        ay = 0.0
        az = 0.0
        drho = 0.0
        mu_max = 0.0
        if boundary_uniform_depth > 0.0:
            k_over_beta = boundary_scale * boundary_uniform_depth
        else:
            k_over_beta = boundary_scale * max(still_water_level - za, boundary_depth_floor)
        for k in range(nbr_start[a], nbr_start[a + 1]):
            b = nbr_index[k]
            xb, yb, zb = _components(positions, b, dim)
            rx = xa - xb
            ry = ya - yb
            rz = za - zb
            r2 = rx * rx + ry * ry + rz * rz
            if r2 >= support2:
                continue
            f = wendland_gradient_factor(math.sqrt(r2), h, normalisation)
            gx = f * rx
            gy = f * ry
            gz = f * rz
            ub, vb, wb = _components(velocities, b, dim)
            vx = ua - ub
            vy = va - vb
            vz = wa - wb
            m_b = masses[b]
            rho_b = densities[b]
            v_dot_grad = vx * gx + vy * gy + vz * gz
            drho += m_b * v_dot_grad
            # pressure
            p_term = pa_term + pressures[b] / (rho_b * rho_b)
            # laminar viscosity (Morris et al. 1997 / Lo & Shao 2002 form)
            r_dot_grad = rx * gx + ry * gy + rz * gz
            visc = m_b * 4.0 * laminar_viscosity * r_dot_grad / ((rho_a + rho_b) * (r2 + eta2))
            ax += -m_b * p_term * gx + visc * vx
            ay += -m_b * p_term * gy + visc * vy
            az += -m_b * p_term * gz + visc * vz
            v_dot_r = vx * rx + vy * ry + vz * rz
            mu = h * v_dot_r / (r2 + eta2)
            if abs(mu) > mu_max:
                mu_max = abs(mu)
            if artificial_viscosity_alpha > 0.0 and v_dot_r < 0.0:
                c_b = reference_sound_speed * (rho_b / reference_density) ** half_gm1
                pi_ab = -artificial_viscosity_alpha * 0.5 * (c_a + c_b) * mu / (0.5 * (rho_a + rho_b))
                ax -= m_b * pi_ab * gx
                ay -= m_b * pi_ab * gy
                az -= m_b * pi_ab * gz
            if use_sps:
                sxx = txx + stress_over_rho2[b, XX]
                sxy = txy + stress_over_rho2[b, XY]
                sxz = txz + stress_over_rho2[b, XZ]
                syy = tyy + stress_over_rho2[b, YY]
                syz = tyz + stress_over_rho2[b, YZ]
                szz = tzz + stress_over_rho2[b, ZZ]
                ax += m_b * (sxx * gx + sxy * gy + sxz * gz)
                ay += m_b * (sxy * gx + syy * gy + syz * gz)
                az += m_b * (sxz * gx + syz * gy + szz * gz)
            if delta_factor > 0.0:
                rho_h = reference_density * ((1.0 + reference_density * gravity * rz / stiffness_b)
                                             ** inv_gamma - 1.0)
                # r_ba·∇_a W_ab = −r_dot_grad
                drho += delta_factor * (m_b / rho_b) * (rho_b - rho_a - rho_h) * (-r_dot_grad) / (r2 + eta2)
        for k in range(fixed_start[a], fixed_start[a + 1]):
            fx, fy, fz = _boundary_force(xa, ya, za, fixed_boundary_positions, fixed_index[k], dim, h,
                                         support2, k_over_beta)
            ax += fx
            ay += fy
            az += fz
        for k in range(moving_start[a], moving_start[a + 1]):
            fx, fy, fz = _boundary_force(xa, ya, za, moving_boundary_positions, moving_index[k], dim, h,
                                         support2, k_over_beta)
            ax += fx
            ay += fy
            az += fz
        az -= gravity
        acceleration[a, 0] = ax
        if dim == 3:
            acceleration[a, 1] = ay
        acceleration[a, dim - 1] = az
        density_rate[a] = drho
        max_mu[a] = mu_max


@njit(cache=True, parallel=True)
def shepard_filter(positions, densities, masses, nbr_start, nbr_index, smoothing_length, normalisation,
                   out_densities):
    """ρ_a ← Σ_b m_b W_ab / Σ_b (m_b/ρ_b) W_ab over fluid neighbours including a (methods.md §6)."""
    n, dim = positions.shape
    h = smoothing_length
    support2 = 4.0 * h * h
    w0 = wendland(0.0, h, normalisation)
    for a in prange(n):
        xa, ya, za = _components(positions, a, dim)
        num = masses[a] * w0
        den = masses[a] / densities[a] * w0
        for k in range(nbr_start[a], nbr_start[a + 1]):
            b = nbr_index[k]
            xb, yb, zb = _components(positions, b, dim)
            rx = xa - xb
            ry = ya - yb
            rz = za - zb
            r2 = rx * rx + ry * ry + rz * rz
            if r2 >= support2:
                continue
            w = wendland(math.sqrt(r2), h, normalisation)
            num += masses[b] * w
            den += masses[b] / densities[b] * w
        out_densities[a] = num / den


@njit(cache=True, parallel=True)
def _row_norms(arr):
    n, dim = arr.shape
    out = np.empty(n)
    for i in prange(n):
        s = 0.0
        for k in range(dim):
            s += arr[i, k] * arr[i, k]
        out[i] = math.sqrt(s)
    return out


def time_step(acceleration, max_mu, densities, eddy_viscosity, smoothing_length, reference_density,
              reference_sound_speed, gamma, laminar_viscosity, cfl_factor):
    """Δt = C · min(√(h/max|f|), h/(c_max + max μ), 0.125 h²/(ν0 + max ν_t)) (methods.md §7)."""
    h = smoothing_length
    fmax = float(_row_norms(acceleration).max()) if acceleration.shape[0] else 0.0
    dt_force = math.sqrt(h / fmax) if fmax > 0.0 else math.inf
    rho_max = float(densities.max()) if densities.size else reference_density
    c_max = reference_sound_speed * (rho_max / reference_density) ** (0.5 * (gamma - 1.0))
    mu = float(max_mu.max()) if max_mu.size else 0.0
    dt_courant = h / (c_max + mu)
    nu = laminar_viscosity + (float(eddy_viscosity.max()) if eddy_viscosity.size else 0.0)
    dt_visc = 0.125 * h * h / nu if nu > 0.0 else math.inf
    return cfl_factor * min(dt_force, dt_courant, dt_visc)
