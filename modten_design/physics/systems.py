"""The equilibrium equations of a :class:`~.model.Model`, for the solvers: the residual and
its Jacobian from the symbolic core, the chain (generator) form for long chains, and the
system with displacement-controlled tendons and contacts.  A mixin of ``Model``: these
methods use its symbolic core (``_q``, ``_p_sym``, ``_ell``, …, built on first use).
"""
from __future__ import annotations

import casadi as ca

from .rotations import skew_sx
from .stored import stored_function
from .tendons import joint_tendon_terms_sx, taut_pull

__all__ = ["EquilibriumSystems"]


class EquilibriumSystems:
    """The solver-facing Functions of a model (mixed into :class:`~.model.Model`)."""

    def _dense_ext(self):
        """∂(external-load residual)/∂q as one dense SX matrix (O(n²) blocks, built once)."""
        if self._H_ext is None:
            Bs, AB, Ms, As, diag = self._ext
            n = self.n
            blocks = [[None] * n for _ in range(n)]
            # without moments the loads have a potential and the blocks are symmetric:
            # A − Aᵀ = −[M]× (A = S − tr S I, S = Σ (x − p) fᵀ), so −Bⱼᵀ([M]× + A)B_k =
            # −Bⱼᵀ Aᵀ B_k is the transpose of block (k, j): build the upper triangle only
            symmetric = not self.spec.moment_modules
            for j in range(n):
                CA = None if symmetric else -ca.mtimes(Bs[j].T, skew_sx(Ms[j]) + As[j])
                for k in range(n):
                    if j < k:
                        blocks[j][k] = -ca.mtimes(Bs[j].T, AB[k])
                    elif j > k and symmetric:
                        blocks[j][k] = blocks[k][j].T
                    elif j > k:
                        blocks[j][k] = ca.mtimes(CA, Bs[k])
                    else:
                        blocks[j][k] = diag[j]
            self._H_ext = ca.vertcat(*[ca.horzcat(*row) for row in blocks])
        return self._H_ext

    @property
    def _H_base(self):
        return self._H_joint + self._dense_ext()

    def _equilibrium(self, Teff, dense_ext=True):
        """Residual r(q) = ∂U/∂q − Q (tendons at tensions ``Teff``) and ∂r/∂q, symbolic
        (``dense_ext`` False: without the external loads' blocks, which are then added by
        the caller from their generators)."""
        q = self._q
        res, jac = self._g_base, (self._H_base if dense_ext else self._H_joint)
        if self.m and self._friction_forces is not None:
            ft = sum(Teff[j] * self._friction_forces[j] for j in range(self.m))
            res = res + ft
            jac = jac + ca.jacobian(ft, q)
        elif self.m and self._span_terms is not None:
            E = self._E
            p = self._p_sym
            tr, ta = self._p(p, "tendon_radius"), self._p(p, "tendon_angle")
            h = self._p(p, "joint_length")
            gs, Hs = [], []
            for i in range(self.n):
                spans = [(Teff[j], tr[j] * ca.cos(ta[j]), tr[j] * ca.sin(ta[j]), tr[j], h[i] / 2)
                         for j, end in enumerate(self.spec.tendon_ends) if i <= end]
                g_w, H_w = joint_tendon_terms_sx(self._span_cd[i], self._span_w[i], spans)
                gs.append(ca.mtimes(E.T, g_w))
                Hs.append(ca.mtimes(E.T, ca.mtimes(H_w, E)))
            res = res + ca.vertcat(*gs)
            jac = jac + ca.diagcat(*Hs)
        elif self.m:
            res = res + ca.mtimes(self._J_ell.T, Teff)
            jac = jac + ca.hessian(ca.dot(Teff, self._ell), q)[0]
        return res, jac

    # ------------------------------------------------------------------ solver systems
    def chain_system(self):
        """casadi Function of the unconstrained equilibrium in generator form, for solvers
        whose cost grows linearly with the number of joints (:mod:`modten_design.statics`).

        ``chain(q, p) -> (F, D, B, U, L)``: the residual ``F`` (q_size,) of :attr:`residual`
        and its Jacobian ``J`` as blocks of ``dof`` rows/columns per joint: diagonal blocks
        ``D`` (dof, n·dof) side by side, and ``J[j, k] = −B_jᵀ U_k`` (j < k),
        ``J[j, k] = −L_jᵀ B_k`` (j > k) with ``B``, ``U``, ``L`` (3, n·dof): the joints'
        rotation-vector maps B_j, and U_k = A_k B_k, L_j = ([M_j]× + A_j)ᵀ B_j from the loads
        beyond each pivot.  Force-controlled tendons at the ``tension`` parameter; no
        friction (its terms couple joints), displacement control or contact.
        """
        if self._chain_fn is None:
            if self.spec.friction:
                raise ValueError("chain_system has no capstan friction (its terms couple "
                                 "the joints)")
            with self._lock:
                if self._chain_fn is None:
                    self._chain_fn = stored_function(self.spec, ("chain",), self._make_chain)
        return self._chain_fn

    def _make_chain(self):
        self._build_core()
        q, p = self._q, self._p_sym
        F, JF = self._equilibrium(self._p(p, "tension"), dense_ext=False)
        dof = self.spec.dof
        diag = self._ext[4]
        D = ca.horzcat(*[JF[dof * j:dof * (j + 1), dof * j:dof * (j + 1)] + diag[j]
                         for j in range(self.n)])
        Bs, AB, Ls = self._chain
        # common subexpressions: −25 % instructions, but 1.6 s to find at 100 twisting
        # joints: long chains start without (their first solve stays quick)
        return ca.Function("chain", [q, p], [F, D, ca.horzcat(*Bs), ca.horzcat(*AB),
                                             ca.horzcat(*Ls)], {"cse": self.n <= 30})

    def system(self, disp_mask: tuple, contact: bool):
        """casadi Functions of the equilibrium with constraints, for :func:`solve_shape`.

        Unknowns ``z = [q; T_d; λ]``: coordinates, tensions of the displacement-controlled
        tendons (``disp_mask[j]`` True) and contact normal forces (if ``contact``).

        ``KKT(z, p) -> (F, C, J_F, J_C)``: the equilibrium rows
        ``F = r(q) + Σ_d T_d ∇ℓ_d − Σ_c λ_c ∇g_c`` (force-controlled tendons at their
        tension parameter), the constraint values ``C = [s_d; g_c]`` in m (tendon slack
        ``s = Σ h − pull − ℓ(q) + T/k_axial`` with ``pull`` the :func:`~.tendons.taut_pull`
        of the signed command, the tendon's zero and pretension; contact gaps) and their Jacobians in z.  The
        solver closes the system with an active set: ``C_k = 0`` for active constraints,
        ``z_k = 0`` (zero tension or contact force) for the others.

        Returns
        -------
        dict with ``KKT``, ``nz``, ``nd``, ``nc``, ``disp_index``.
        """
        key = (tuple(bool(b) for b in disp_mask), bool(contact))
        if key in self._systems:
            return self._systems[key]
        with self._lock:
            if key not in self._systems:
                self._systems[key] = self._system_record(key)
        return self._systems[key]

    def _system_record(self, key):
        mask, contact = key
        idx = [j for j, b in enumerate(mask) if b]
        nd = len(idx)
        nc = self.n_contacts if contact else 0
        return {"KKT": stored_function(self.spec, ("system",) + key,
                                       lambda: self._make_system(mask, idx, nd, nc)),
                "nz": self.q_size + nd + nc, "nd": nd, "nc": nc, "disp_index": idx}

    def _make_system(self, mask, idx, nd, nc):
        self._build_core()
        q, p = self._q, self._p_sym
        Td = ca.SX.sym("Td", nd)
        lam = ca.SX.sym("lam", nc)
        T = self._p(p, "tension")
        Teff = []
        for j in range(self.m):
            Teff.append(Td[idx.index(j)] if mask[j] else T[j])
        Teff = ca.vertcat(*Teff) if Teff else ca.SX.zeros(0)
        F, JF = self._equilibrium(Teff)
        C = []
        if nd:
            h = self._p(p, "joint_length")
            comp = self._p(p, "tendon_compliance")
            pull = taut_pull(self._p(p, "pull"), self._p(p, "tendon_zero"),
                             self._p(p, "pretension"), comp)
            for k, j in enumerate(idx):
                end = self.spec.tendon_ends[j]
                C.append(ca.sum1(h[0:end + 1]) - pull[j] - self._ell[j] + comp[j] * Td[k])
        if nc:
            F = F - ca.mtimes(self._J_gap.T, lam)
            JF = JF - ca.hessian(ca.dot(lam, self._gap), q)[0]
            C.append(self._gap)
        z = ca.vertcat(q, Td, lam)
        C = ca.vertcat(*C) if C else ca.SX.zeros(0)
        JFz = ca.horzcat(JF, ca.jacobian(F, ca.vertcat(Td, lam))) if nd + nc else JF
        JC = ca.jacobian(C, z) if nd + nc else ca.SX.zeros(0, self.q_size)
        return ca.Function("KKT", [z, p], [F, C, JFz, JC], {"cse": True})
