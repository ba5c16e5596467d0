"""Write the user notebooks of overact_pin from the cell lists in this file (outputs stripped).

The notebooks are written as Python here (jupytext is not a dependency) and committed as
``.ipynb`` files without outputs; ``tests/test_notebooks.py`` checks that the committed files are
exactly what this script writes, and executes each of them.

Usage::

    python notebooks/_build.py           # (re)write every notebook next to this file
    python notebooks/_build.py --check   # exit 1 if a committed notebook differs

Cells whose figure must appear in the executed notebook are built with ``code(..., figure=True)``
(tag ``"figure"``): the test checks that each of them displays an image.
"""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

KERNELSPEC = {"name": "python3", "display_name": "Python 3 (ipykernel)", "language": "python"}

#: The setup cell of every notebook: figures are displayed when a cell returns them
#: (``result.plot()`` as the cell's last line), once, whatever the matplotlib backend.
SETUP_IMPORTS = ("import matplotlib.pyplot as plt",)
SETUP_END = "plt.ioff();  # a cell shows the figure it returns: `result.plot()` as its last line"

VIEWER_NOTE = """\
### Watching it move (Meshcat)

`overact_pin.viewer.show` plays any result with joint trajectories (an open-loop suite, a
kinematic run, a closed-loop run) in a browser page served locally by Meshcat. It needs a
browser to be useful, so the cell below only runs when the environment variable
`OVERACT_PIN_VIEWER` is set (start Jupyter with `OVERACT_PIN_VIEWER=1 jupyter lab`). By hand:

```python
from overact_pin.viewer import show

viewer = show(robot, result, open=True)   # open=True opens the page where there is a display
print(viewer.url)                         # else open this URL (forward the port over SSH)
viewer.close()                            # stops the Meshcat server started by show()
```

From a terminal, `overact-pin view RUN_DIR` plays a saved run.
"""


def md(text: str, **blocks: str) -> nbformat.NotebookNode:
    """Return a markdown cell: ``text`` dedented, then each ``{name}`` replaced by ``blocks``."""
    out = textwrap.dedent(text).strip()
    for name, block in blocks.items():
        out = out.replace("{" + name + "}", block)
    return new_markdown_cell(out)


def code(text: str, figure: bool = False) -> nbformat.NotebookNode:
    """Return a code cell; ``figure=True`` tags it as one that must display a figure."""
    cell = new_code_cell(textwrap.dedent(text).strip())
    if figure:
        cell.metadata["tags"] = ["figure"]
    return cell


def setup_code(imports: str, third_party: tuple[str, ...] = ("import numpy as np",)
               ) -> nbformat.NotebookNode:
    """Return the first code cell: the inline backend, the imports, then ``plt.ioff()``."""
    lines = sorted(SETUP_IMPORTS + third_party)
    text = "\n".join(["%matplotlib inline", *lines, "", textwrap.dedent(imports).strip(), "",
                      SETUP_END])
    return new_code_cell(text)


def viewer_cell(robot: str, result: str) -> nbformat.NotebookNode:
    """Return the guarded viewer cell: it starts Meshcat only if OVERACT_PIN_VIEWER is set."""
    return code(f"""
        import os

        if os.environ.get("OVERACT_PIN_VIEWER"):
            from overact_pin.viewer import show

            viewer = show({robot}, {result}, open=True)
            print("Meshcat viewer:", viewer.url)
        """)


# ----------------------------------------------------------------------------- 01
NB01 = [
    md("""
        # 1. The robot model: a URDF seen through Pinocchio

        The procedure of Evain, Rognant, Alazard and Mignot (IFAC 2017) is demonstrated on a
        planar arm with three revolute joints and two controlled outputs (paper §2, Fig 2): the
        end-effector position $y = h(q) \\in \\mathbb{R}^2$ is controlled with the three relative
        joint rates $\\dot q \\in \\mathbb{R}^3$, one degree of redundancy. Everything the later
        stages need from the robot goes through one object, `Robot`, which asks Pinocchio for

        - the output $y = h(q)$, its Jacobian $J = \\partial h / \\partial q$ (paper eq 5) and
          its kinematic Hessian $H_{ijk} = \\partial^2 y_i / \\partial q_j \\partial q_k$ (the
          second-order model of the EKF allocator, paper eq 8);
        - the rigid-body dynamics $M(q)\\ddot q + C(q, \\dot q)\\dot q + g(q) = \\tau$
          (paper eq 4), used only by the final closed-loop simulation (notebook 5).

        This notebook looks at the model a control engineer works with: the URDF, the
        kinematic quantities at the paper's initial configuration, the low-level joint-rate
        loop, and the singular set where the allocation problem degenerates. The reference for
        every number is `spec/procedure.md` §0–1.
        """),
    setup_code("""
        from overact_pin import Robot
        from overact_pin.robot import shipped_urdf
        from overact_pin.robot_spec import PAPER_Q0
        """),
    md("""
        ## The URDF

        The paper gives only the link lengths (0.4 m each). The shipped URDF completes it as
        `spec/procedure.md` §0 resolves it: uniform 1 kg rods, a horizontal plane (gravity
        does no work), wide joint limits. Any other fixed-base URDF is loaded the same way with
        `Robot.from_urdf(path, ee_frame, output=...)` (notebook 6).
        """),
    code("""
        path = shipped_urdf("planar_3r")
        text = path.read_text()
        print(f"{path.name}: {len(text.splitlines())} lines; the header and the first joint:\\n")
        print("\\n".join(text.splitlines()[:55]))
        """),
    code("""
        robot = Robot.planar_3r()
        print(robot.summary())
        print("reach [m]:", robot.reach, " base output [m]:", robot.base_output)
        print("joint limits [rad]:\\n", robot.q_limits)
        print("joint rate limits [rad/s]:", robot.velocity_limits)
        """),
    md("""
        ## Kinematics at the paper's initial configuration

        Every manoeuvre starts from $q_0 = (5\\pi/6, 2\\pi/3, 2\\pi/3)$ (paper §3.1): the
        three links form an equilateral triangle and the end effector sits on the base,
        $y_0 = (0, 0)$. Two things a control engineer should notice:

        - the first column of $J$ is zero: joint 1 turns the arm about the base, where the end
          effector is, so it cannot move it (to first order);
        - $\\det(JJ^T) = 0.0192\\ \\mathrm{m}^4$ (spec §0): far from zero, $q_0$ is not
          singular even though one joint is useless there.

        `robot.kinematics(q)` returns $(y, J, H)$ in one Pinocchio pass.
        """),
    code("""
        q0 = np.array(PAPER_Q0)
        y, J, H = robot.kinematics(q0)
        print("y(q0) [m] =", y.round(12) + 0.0)
        print("J(q0) [m/rad] =\\n", J.round(4) + 0.0)
        print("det(J J^T) [m^4] =", round(robot.manipulability(q0) ** 2, 6))
        print("H(q0) shape (m, n, n) =", H.shape)
        """),
    code("""
        # the numbers stated above, computed here (the notebook test fails if they change)
        assert np.allclose(y, 0.0, atol=1e-12)          # y0 = (0, 0)
        assert np.allclose(J[:, 0], 0.0, atol=1e-12)    # joint 1 cannot move the end effector
        assert round(robot.manipulability(q0) ** 2, 4) == 0.0192  # det(J J^T) [m^4]
        """),
    md("""
        **Check a new robot's derivatives.** `spec/procedure.md` §0 warns that Pinocchio's
        kinematic Hessian is stored column-major and is easy to read transposed. `Robot`
        handles it, and its tests compare $J$ and $H$ with finite differences on the planar arm
        and on the Panda; for your own URDF the same two lines are a cheap sanity check
        ($H_{:,:,k} = \\partial J / \\partial q_k$).
        """),
    code("""
        eps = 1e-6
        E = np.eye(robot.n)
        J_fd = np.column_stack(
            [(robot.output(q0 + eps * e) - robot.output(q0 - eps * e)) / (2 * eps) for e in E])
        H_fd = np.stack(
            [(robot.jacobian(q0 + eps * e) - robot.jacobian(q0 - eps * e)) / (2 * eps) for e in E],
            axis=2)
        print(f"max |J - J_fd| = {np.abs(J - J_fd).max():.1e},  "
              f"max |H - H_fd| = {np.abs(H - H_fd).max():.1e}")
        """),
    md("""
        ## Dynamics and the low-level joint-rate loop

        The joints are driven by a low-level controller that the paper considers fixed (§2):
        $\\tau = k_w M(q_m)(\\dot q_d - \\dot q_m) + \\hat C(q_m, \\dot q_m)$. With an exact
        model it cancels the nonlinear effects and leaves a first-order joint-rate lag
        $\\ddot q = k_w(\\dot q_d - \\dot q)$, which is why the allocator can be tuned and
        identified on the kinematic model $q_{k+1} = q_k + T_s \\dot q_d$ (spec §1, default
        $k_w = 100$ rad/s). Pinocchio's inverse dynamics computes exactly that torque; the
        forward dynamics confirms the lag. Notebook 5 breaks this assumption on purpose (model
        error, delay, smaller $k_w$).
        """),
    code("""
        qdot = np.array([0.5, -0.3, 0.2])      # a joint-rate state [rad/s]
        print("M(q0) [kg m^2] =\\n", robot.mass_matrix(q0).round(4))
        print("C(q0, qdot) qdot + g [N m] =", robot.nonlinear_effects(q0, qdot).round(5))
        print("g(q0) [N m] =", robot.gravity(q0), "(horizontal plane)")

        kw = 100.0                             # spec §1 [rad/s]
        qdot_d = np.array([1.0, 0.0, 0.0])     # what an allocator asks for [rad/s]
        tau = robot.inverse_dynamics(q0, qdot, kw * (qdot_d - qdot))  # k_w M (qd_d - qd) + C qd + g
        print("qddot under the low-level law:", robot.forward_dynamics(q0, qdot, tau).round(9))
        print("k_w (qdot_d - qdot):           ", kw * (qdot_d - qdot))
        """),
    md("""
        ## The singular set

        The allocation problem $\\dot y_d = J(q)\\dot q$ (paper eq 3) loses a direction where
        $J$ loses rank, $\\det(JJ^T) = 0$. For the planar arm this happens exactly when all the
        links are collinear, $q_2, q_3 \\in \\{0, \\pi\\}$, whatever $q_1$ (spec §0):

        - fully stretched ($q_2 = q_3 = 0$, $|y| = 1.2$ m): the workspace boundary, where every
          manoeuvre of the tuning ends (paper §3.1: "towards the saturation in position");
        - three folded configurations, the one with $|y| = 0.4$ m lying inside the workspace,
          where a straight path from $q_0$ can pass (notebook 2 shows the untuned EKF doing so);
        - $y = 0$ is **not** singular (the triangle of $q_0$).

        Left: $\\det(JJ^T)$ over $(q_2, q_3)$ from a batched Pinocchio pass. Right: the
        manipulability $\\sqrt{\\det(JJ^T)}$ of random configurations against the distance
        of their end effector from the base: it can only vanish on the circles $|y| = 0.4$ m and
        $|y| = 1.2$ m.
        """),
    code("""
        # the singular configurations stated above: collinear links, |y| = 1.2 m or 0.4 m
        for q2, q3, radius in ((0, 0, 1.2), (0, np.pi, 0.4), (np.pi, 0, 0.4), (np.pi, np.pi, 0.4)):
            q = np.array([0.0, q2, q3])
            assert robot.manipulability(q) < 1e-12
            assert abs(np.linalg.norm(robot.output(q)) - radius) < 1e-12
        assert robot.manipulability(np.array(PAPER_Q0)) > 0.1  # y = 0 is not singular
        """),
    code("""
        q23 = np.linspace(-np.pi, np.pi, 181)
        G2, G3 = np.meshgrid(q23, q23, indexing="ij")
        Q = np.column_stack([np.zeros(G2.size), G2.ravel(), G3.ravel()])  # q1 changes nothing
        _, JQ = robot.jacobian_batch(Q)
        det = np.linalg.det(JQ @ JQ.transpose(0, 2, 1)).reshape(G2.shape)

        Qr = np.random.default_rng(0).uniform(-np.pi, np.pi, size=(20000, robot.n))
        Yr, Jr = robot.jacobian_batch(Qr)
        w = np.sqrt(np.maximum(np.linalg.det(Jr @ Jr.transpose(0, 2, 1)), 0.0))

        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5), layout="constrained")
        cs = ax1.contourf(np.degrees(G2), np.degrees(G3), det, levels=30, cmap="viridis")
        ax1.contour(np.degrees(G2), np.degrees(G3), det, levels=[2e-3], colors="w",
                    linewidths=0.8)
        ends = (-180, 0, 180)
        corners = np.array([(a, b) for a in ends for b in ends])
        ax1.plot(corners[:, 0], corners[:, 1], "wx", ms=9, mew=2, label="q2, q3 ∈ {0, ±π}")
        ax1.plot(*np.degrees(q0[1:]), "r*", ms=14, label="paper's q0")
        ax1.set(xlabel="q2 [deg]", ylabel="q3 [deg]", title="det(J Jᵀ) [m⁴] (white: 2e-3)")
        ax1.legend(loc="lower left", fontsize=8)
        fig.colorbar(cs, ax=ax1)
        ax2.plot(np.linalg.norm(Yr, axis=1), w, ",", color="C0", alpha=0.5)
        for r in (0.4, 1.2):
            ax2.axvline(r, color="C3", ls="--", lw=1)
        ax2.plot([0.0], [robot.manipulability(q0)], "r*", ms=14, label="paper's q0 (y = 0)")
        ax2.set(xlabel="|y − y_base| [m]", ylabel="√det(J Jᵀ) [m²]",
                title="manipulability of 20 000 random configurations")
        ax2.legend()
        fig
        """, figure=True),
    md("""
        **What this means for the rest.** A pseudo-inverse $J^+$ scales as $1/\\sigma_{min}$
        near these configurations and has no way out of them (at exactly $q = 0$ an inward
        command is outside the range of $J$). This is why the paper's allocator carries the
        pseudo-measurement $\\kappa = (1 + 1000\\det JJ^T)^{-5}$ (eq 9): it is $\\approx 0$
        away from the singular set and $\\to 1$ on it, where it pushes $\\Delta q$ away from
        zero. Notebook 2 compares the allocators there.
        """),
    md(VIEWER_NOTE),
    md("""
        The cell below plays a short kinematic run of the paper's EKF allocator from $q_0$
        (notebook 2 explains `simulate_kinematic`).
        """),
    code("""
        from overact_pin import simulate_kinematic

        run = simulate_kinematic(robot, "ekf", q0, ydot_d_fn=np.array([1.0, 0.0]), duration=1.0)
        print("end-effector position after 1 s [m]:", run.y[-1].round(3))
        """),
    viewer_cell("robot", "run"),
]

# ----------------------------------------------------------------------------- 02
ALLOCATOR_TABLE = "\n".join([
    "| name | law |",
    "|---|---|",
    "| `ekf` | extended Kalman filter on $(\\Delta q, \\Delta q\\circ\\Delta q, \\Delta y)$ "
    "with the second-order kinematics and the singularity pseudo-measurement $\\kappa$ "
    "(eqs 7–9) |",
    "| `pinv` | Moore–Penrose pseudo-inverse $\\dot q = J^+ \\dot y_d$ |",
    "| `dls` | damped least squares $\\dot q = J^T(JJ^T + \\lambda^2 I)^{-1}\\dot y_d$ "
    "(paper eq 6; constant λ or Nakamura–Hanafusa) |",
    "| `gradient_projection` | $J^+\\dot y_d$ + null-space motion up the manipulability "
    "gradient (Yoshikawa) |",
    "| `qp` | joint-rate-limited least squares (qpsolvers + daqp) |",
    "| `sr_dither` | singularity-robust inverse with dither "
    "$J^T(JJ^T + \\lambda E(t))^{-1}\\dot y_d$ (Wie et al., the CMG steering law) |",
])

NB02 = [
    md("""
        # 2. Allocators side by side

        An allocator turns the output-rate command $\\dot y_d$ of the high-level controller
        into joint-rate commands $\\dot q_d$ every $T_s = 0.01$ s (paper §3, Fig 3). The
        package has the paper's EKF allocator (§3.2, eqs 7–9; `spec/procedure.md` §2) and five
        classical ones behind the same interface (`reset(q0)`, `step(q, ydot_d)`):

        {ALLOCATOR_TABLE}

        Two experiments: all of them on the **same manoeuvre suite** (the one the tuning uses,
        paper §3.1), then the **singularity escape** that motivates the paper's allocator.
        The EKF here is *untuned* (the default of spec §2); notebook 3 tunes it.
        """, ALLOCATOR_TABLE=ALLOCATOR_TABLE),
    setup_code("""
        from overact_pin import (
            ManeuverSuite,
            Robot,
            available_allocators,
            evaluate_open_loop,
            make_allocator,
            simulate_kinematic,
        )
        """),
    code("""
        robot = Robot.planar_3r()
        allocators = {name: make_allocator(name, robot) for name in available_allocators()}
        allocators["ekf, no κ"] = make_allocator("ekf", robot, kappa=False)  # eq 9 removed
        for label, alloc in allocators.items():
            print(f"{label:20s} {type(alloc.params).__name__}")
        print("\\nEKF default (spec §2): Qd =", allocators["ekf"].params.qd)
        print("                        Rd =", allocators["ekf"].params.rd)
        """),
    md("""
        ## The same manoeuvres for every allocator

        From $q_0$ the command is a step $\\dot y_d = V(\\cos\\theta_i, \\sin\\theta_i)$,
        $V = 1$ m/s, in $N$ directions $\\theta_i = 2\\pi i/N$, run on the kinematic model
        until the end effector reaches 99.5 % of the reach (spec §3). Per direction, the two
        criteria of the tuning (paper §3.1):

        - the **deviation**: the largest angle between an output step $\\Delta y_k$ and the
          commanded direction (the allocator's "errors to avoid singularities");
        - the **time to saturation** (10 s penalty if the arm never gets there: stuck).

        The paper does not give $N$; spec §3 uses 36, this notebook 12 to stay fast.
        """),
    code("""
        suite = ManeuverSuite(n_directions=12)
        # the settings stated above (spec §3): V = 1 m/s, 99.5 % of the reach, 10 s penalty
        assert (suite.speed, suite.saturation_fraction, suite.penalty_time) == (1.0, 0.995, 10.0)
        assert suite.ts == 0.01 and suite.n_directions == 12
        results = {label: evaluate_open_loop(robot, alloc, suite)
                   for label, alloc in allocators.items()}
        print(f"{'allocator':20s} {'max dev [deg]':>14s} {'mean T_sat [s]':>15s} "
              f"{'saturated':>10s} {'feasible':>9s}")
        for label, res in results.items():
            print(f"{label:20s} {res.max_deviation_deg:14.2f} {res.mean_time_to_saturation:15.3f} "
                  f"{int(res.reached.sum()):>6d}/{len(res.reached):<3d} {str(res.feasible):>9s}")

        # what the text below says about these numbers
        exact = ["pinv", "dls", "gradient_projection", "qp"]   # first-order exact
        others = [label for label in results if not label.startswith("ekf")]
        assert max(results[a].max_deviation_deg for a in exact) < 10      # a few degrees
        assert all(results["ekf"].mean_time_to_saturation
                   > results[a].mean_time_to_saturation for a in others)  # the EKF is slower
        assert results["ekf"].max_deviation_deg > 10 * max(
            results[a].max_deviation_deg for a in others)                 # far more, once
        assert np.sum(results["ekf"].deviation_deg > 10) == 1
        assert results["ekf, no κ"].max_deviation_deg < results["ekf"].max_deviation_deg / 5
        """),
    code("""
        theta = np.degrees(np.arctan2(suite.directions(2)[:, 1], suite.directions(2)[:, 0])) % 360
        order = np.argsort(theta)
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True, layout="constrained")
        for label, res in results.items():
            ax1.semilogy(theta[order], res.deviation_deg[order], "o-", ms=3, label=label)
            ax2.plot(theta[order], res.time_to_saturation[order], "o-", ms=3, label=label)
        ax1.set(ylabel="max deviation [deg]", title="the same 12 manoeuvres, V = 1 m/s")
        ax2.set(xlabel="direction θ [deg]", ylabel="time to saturation [s]")
        for ax in (ax1, ax2):
            ax.grid(True, which="both", alpha=0.3)
        ax1.legend(fontsize=8, ncol=3)
        fig
        """, figure=True),
    md("""
        **Reading it.** The classical allocators `pinv`, `dls`, `gradient_projection` and `qp`
        are *first-order exact*: every sample they solve $J\\Delta q = T_s\\dot y_d$ (to
        their damping), and their few degrees of deviation are the second-order term of the
        kinematics over a 1 cm step plus the slowdown at the boundary; `sr_dither` adds its
        dither, a deliberate error off the command. The untuned EKF is slower (its state
        transition $A$ = 2/3, 4/9, 1/2 per sample makes it a low-pass filter, paper eq 7)
        and, in one direction, deviates by far more: its path
        passes close to the folded singular configuration at $|y| = 0.4$ m (notebook 1),
        $\\kappa$ rises towards 1 and the arm reconfigures its elbow, jerking the end effector
        sideways for a few samples. Without $\\kappa$ the same filter does not jerk, but it
        cannot leave an exact singularity (below). Both effects are what the genetic tuning of
        $Q$ and $R$ trades off (notebook 3). Fig 6 of the paper for the untuned EKF:
        """),
    code("""
        results["ekf"].plot()
        """, figure=True),
    md("""
        ## The singularity escape (spec §2)

        Start **exactly stretched**, $q = 0$ ($|y| = 1.2$ m, $J$ of rank 1) and command the end
        effector inwards, $\\dot y_d = (-1, 0)$ m/s, for 1 s. The inward direction is outside
        the range of $J(0)$: an allocator built on $J$ alone (`pinv`, `dls`, `qp`) computes
        $\\dot q = 0$ and stays there forever. The dither of `sr_dither` turns its answer out
        of the singular direction, and the arm leaves. The EKF's pseudo-measurement
        $\\kappa\\mathbf{1}$ (eq 9) equals 1 at the singularity and asks for a non-zero
        $\\Delta q$, which bends the arm; once bent, the first-order terms take over and
        $\\kappa$ fades. The gradient projection also leaves, pushed by its null-space term,
        but through enormous joint rates (its $J^+$ blows up next to the singularity).

        Second start, **almost stretched**, $q = (0, 10^{-3}, 10^{-3})$: the inward direction
        is now in the range of $J$ but with a tiny singular value, and $J^+$ answers with huge
        joint rates that throw the arm off its path; damping (`dls`) and rate limits (`qp`)
        keep them bounded. Compare the peak joint rates $|\\dot q_d|_{max}$ [rad/s].
        """),
    code("""
        command = np.array([-1.0, 0.0])
        starts = {"exactly stretched": np.zeros(3), "almost stretched": np.array([0, 1e-3, 1e-3])}
        escape = {}
        print(f"{'allocator':20s} " + "".join(f"{s:>34s}" for s in starts))
        for label, alloc in allocators.items():
            runs = [simulate_kinematic(robot, alloc, q, ydot_d_fn=command, duration=1.0)
                    for q in starts.values()]
            escape[label] = runs
            cells = "".join(f"  y(1 s) = ({r.y[-1, 0]:6.3f}, {r.y[-1, 1]:6.3f}), "
                            f"|qd|max {np.abs(r.qdot_d).max():6.1f}" for r in runs)
            print(f"{label:20s}{cells}")

        # what the text above says: stuck at q = 0 (exactly no motion) or leaving; bounded rates
        stretched = {label: runs[0] for label, runs in escape.items()}
        for label in ("pinv", "dls", "qp", "ekf, no κ"):
            assert not np.any(stretched[label].qdot_d)
            assert np.array_equal(stretched[label].y[-1], stretched[label].y[0])
        for label in ("ekf", "gradient_projection", "sr_dither"):
            assert stretched[label].y[-1, 0] < 1.0
        assert np.abs(stretched["gradient_projection"].qdot_d).max() > 100   # enormous rates
        almost = {label: np.abs(runs[1].qdot_d).max() for label, runs in escape.items()}
        assert almost["pinv"] > 1e3 * max(almost["dls"], almost["qp"])    # damping, limits
        """),
    code("""
        fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True, layout="constrained")
        for ax, (i, start) in zip(axes, enumerate(starts), strict=True):
            for label, runs in escape.items():
                ax.plot(runs[i].t, runs[i].y[:, 0], lw=1.5, label=label)
            t = escape["ekf"][i].t
            ax.plot(t, 1.2 - t, "k--", lw=0.8, label="commanded y₁ = 1.2 − t")
            ax.set(title=f"start {start}, ẏ_d = (−1, 0) m/s", xlabel="t [s]", ylabel="y₁ [m]")
            ax.grid(True, alpha=0.3)
        axes[0].legend(fontsize=8)
        fig
        """, figure=True),
    md("""
        The EKF run from the exact singularity in detail (`KinematicResult.plot()`): the path
        and the joint rates. Its covariance monitor (`result.monitor`) records $\\kappa$ and the
        extreme eigenvalues of $P$ at every step: $\\kappa$ starts at 1 and dies out as
        $\\det(JJ^T)$ grows; $P$ stays bounded and positive definite, the practical stability
        check of spec §2 (after Song & Grizzle 1995, paper §3.1) that the tuning uses to reject
        settings.
        """),
    code("""
        ekf_run = escape["ekf"][0]
        ekf_run.plot()
        """, figure=True),
    code("""
        mon = ekf_run.monitor
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 3.5), layout="constrained")
        ax1.plot(ekf_run.t[:-1], mon["kappa"])
        ax1.set(xlabel="t [s]", ylabel="κ [-]", title="singularity pseudo-measurement (eq 9)")
        ax2.semilogy(ekf_run.t[:-1], mon["p_eig_min"], label="λ_min(P)")
        ax2.semilogy(ekf_run.t[:-1], mon["p_eig_max"], label="λ_max(P)")
        ax2.set(xlabel="t [s]", title="EKF covariance: bounded, positive definite")
        ax2.legend()
        for ax in (ax1, ax2):
            ax.grid(True, which="both", alpha=0.3)
        fig
        """, figure=True),
    md(VIEWER_NOTE),
    viewer_cell("robot", 'escape["ekf"][0]'),
]

# ----------------------------------------------------------------------------- 03
NB03 = [
    md("""
        # 3. Genetic tuning of the EKF allocator

        The EKF allocator has no analytic tuning rule: its parameters are the diagonals of
        the process and measurement covariances, $P_{alloc} = \\{\\mathrm{diag}\\,R,
        \\mathrm{diag}\\,Q\\}$, 16 numbers for the planar arm (paper §3.2). The paper tunes them
        with a multi-objective genetic algorithm (MOGA-II, 10 generations of 40 individuals,
        paper §3.2 and Fig 4) on the manoeuvre suite of notebook 2, minimising both criteria
        (paper §3.1): the maximum direction deviation and the mean time to saturation. A
        setting whose covariance $P$ loses positive definiteness or grows without bound is
        infeasible (the stability check of spec §2).

        `tune_allocator` does this with NSGA-II (pymoo, the open counterpart of MOGA-II), over
        the log10 of the diagonals within ±2 decades of the untuned default (spec §4). Here a
        small budget (4 generations of 16 on 12 directions) keeps the notebook quick to run;
        the paper's budget is the default (`generations=10, population=40`).
        """),
    setup_code("""
        from overact_pin import (
            ManeuverSuite,
            Robot,
            SearchSpace,
            evaluate_open_loop,
            tune_allocator,
        )
        """, third_party=()),
    code("""
        robot = Robot.planar_3r()
        suite = ManeuverSuite(n_directions=12)
        space = SearchSpace.default(robot)            # "full": one gene per diagonal entry
        print(f"{space.size} genes (log10), e.g.")
        for name, (lo, hi) in list(zip(space.names, space.bounds, strict=True))[::3]:
            print(f"  {name:10s} [{lo:5.1f}, {hi:5.1f}]")
        tied = SearchSpace.default(robot, form="tied")  # one gene per block
        print(f"tied form: {tied.size} genes {tied.names}")
        """),
    md("""
        ## The run

        `progress` is called after each generation (and its checkpoint, when a `checkpoint`
        file is given: an interrupted run continues with `resume=True` and ends with exactly
        the numbers of an uninterrupted one). `workers=N` or `dask=...` evaluate each generation
        in parallel with identical results.
        """),
    code("""
        def progress(generation, generations, info):
            print(f"generation {generation}/{generations}: {info['feasible']} feasible of "
                  f"{info['evaluated']}, best deviation {info['best_deviation_deg']:.3g} deg, "
                  f"front of {info['front_size']}")


        tuning = tune_allocator(robot, suite, space, generations=4, population=16, rng=0,
                                progress=progress)
        """),
    md("""
        ## The Pareto front (paper Fig 5)

        Every evaluated individual, coloured by generation (grey crosses: infeasible), the
        non-dominated feasible ones (the front) and the chosen design point. Individuals at a
        mean of 10 s reached the boundary in no direction within $t_{max}$ (the penalty time
        of spec §3: too sluggish, or stuck). The time criterion has a hard floor, the distance
        to the saturation radius at $V$ (1.194 m at 1 m/s), so the front is nearly flat in time
        and spans decades in deviation: a few hundredths of a second are bought with a lot of
        deviation. The paper keeps "the setting that minimises the deviation" (§3.2),
        `TuningResult.chosen`.
        """),
    code("""
        tuning.plot()
        """, figure=True),
    code("""
        front = tuning.front
        # the floor stated above: the saturation radius 0.995 x 1.2 = 1.194 m at V = 1 m/s
        radius = suite.saturation_fraction * robot.reach
        assert round(radius, 3) == 1.194 and suite.speed == 1.0
        assert tuning.individuals.criteria[:, 1].min() >= radius / suite.speed - suite.ts
        assert suite.penalty_time == 10.0  # "a mean of 10 s": the penalty time of spec §3
        print(f"front ({len(front)} points), sorted by deviation:")
        for i, (dev, t_sat) in enumerate(front.criteria):
            print(f"  [{i}] max deviation {dev:8.3f} deg, mean time to saturation {t_sat:.3f} s")
        print("\\nchosen (front[0]) criteria:", tuning.chosen_criteria.round(3))
        genes = tuning.individuals.genes[tuning.chosen_index]
        print("chosen genes - untuned default [decades]:")
        for name, g, c in zip(space.names, genes, space.center, strict=True):
            print(f"  {name:10s} {g - c:+.2f}")
        """),
    md("""
        ## Another point of the front

        `pick(index=...)` takes any point of the front (0 is the chosen one, −1 the fastest);
        `pick(weights=(w_deviation, w_time))` the one minimising a weighted sum of the two
        normalised criteria. Each returns `EKFParams`, accepted as they are by
        `evaluate_open_loop`, `make_allocator("ekf", robot, params=...)` and the closed loop.
        Below, the suite re-run with the untuned default, the chosen point and the fastest
        point: one sees the criteria the tuning optimised.
        """),
    code("""
        candidates = {
            "untuned default": "ekf",
            "chosen (min deviation)": tuning.chosen,
            "balanced (1, 1)": tuning.pick(weights=(1.0, 1.0)),
            "fastest": tuning.pick(index=-1),
        }
        open_loops = {label: evaluate_open_loop(robot, p, suite) for label, p in candidates.items()}
        for label, res in open_loops.items():
            print(f"{label:24s} max deviation {res.max_deviation_deg:8.3f} deg, mean time to "
                  f"saturation {res.mean_time_to_saturation:.3f} s, feasible {res.feasible}")
        """),
    md("""
        The chosen point's open loop (paper Fig 6): the deviation per direction, the time to
        saturation, and the end-effector paths, the worst direction in red. Compare with the
        untuned EKF's Fig 6 in notebook 2. The paper checks at this point whether the result is
        "compatible with the performance required" and tunes again if not (§3.2); the worst
        manoeuvre's time history is notebook 4's Fig 9. This open loop is what notebook 4
        identifies.
        """),
    code("""
        open_loops["chosen (min deviation)"].plot()
        """, figure=True),
    md("""
        ## Full or tied search space

        With 16 genes and 64 evaluations the search is sparse; the "tied" form (one gene per
        block, 6 genes: one variance for all the joints, spec §2) searches a smaller space,
        which pays with a small budget, while the full form can weight the joints differently
        given the paper's budget. The fronts of both runs, same budget and seed:
        """),
    code("""
        tuning_tied = tune_allocator(robot, suite, tied, generations=4, population=16, rng=0)
        fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
        for label, res in (("full (16 genes)", tuning), ("tied (6 genes)", tuning_tied)):
            F = res.front.criteria
            ax.step(F[:, 0], F[:, 1], "o-", where="post", ms=4, label=label)
        ax.set(xscale="log", xlabel="max deviation [deg]", ylabel="mean time to saturation [s]",
               title="Pareto fronts, 4 generations × 16")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        fig
        """, figure=True),
    md("""
        ## Is the EKF the better allocator? Every allocator tuned the same way

        The paper tunes only its EKF. A fair comparison tunes the classical allocators too,
        with the same NSGA-II, budget, seed and suite. Each parameter class declares what may
        be tuned (`params.tunable(robot)`: log or linear bounds around its documented
        default): λ of the damped least squares (and the threshold w0 of its Nakamura–Hanafusa
        variant), the null-space gain of the gradient projection, the damping of the QP (its
        rate limits are the robot's). `tune_allocator(robot, suite, allocator="dls")` tunes
        any of them; `compare_allocators` tunes them all, overlays their fronts (Fig 5 for
        every allocator), measures each front's hypervolume against one common reference
        point, and runs each chosen point in closed loop (the paper's PI, 6.56 + 13.74/s) on
        its worst open-loop direction. Same small budget as above for every allocator:
        3 generations of 8 on 12 directions.
        """),
    code("""
        from overact_pin.allocators import DLSParams
        from overact_pin.pipeline.compare import Candidate, compare_allocators

        for params in (DLSParams(), DLSParams(variant="nakamura")):
            for p in params.tunable(robot):
                print(f"{type(params).__name__}({params.variant}): {p.name} in "
                      f"[{p.lower:.3g}, {p.upper:.3g}] {p.unit} ({p.scale}), default {p.default}")
        candidates = [Candidate("ekf", "ekf"), Candidate("dls", "dls"),
                      Candidate("dls_nakamura", "dls", DLSParams(variant="nakamura")),
                      Candidate("gradient_projection", "gradient_projection"),
                      Candidate("qp", "qp")]
        comparison = compare_allocators(robot, suite, candidates=candidates, generations=3,
                                        population=8, rng=0)
        print()
        for row in comparison.table():
            print(f"{row['label']:20s} best max dev {row['best_max_deviation_deg']:7.3f} deg, "
                  f"best mean T_sat {row['best_mean_time_to_saturation_s']:.3f} s, HV "
                  f"{row['hypervolume_deg_s']:6.3f} deg·s, closed loop max path deviation "
                  f"{1e3 * row['closed_loop_max_path_deviation_m']:5.1f} mm")
        """),
    code("""
        comparison.plot()
        """, figure=True),
    md("""
        **Reading it.** In the open-loop criteria the tuned classical allocators do better
        than the EKF at this budget: each reaches a smaller deviation and each front has a
        larger hypervolume. They are first-order exact (notebook 2), so one or two
        parameters suffice, while the EKF searches 16 genes with 24 evaluations. In closed
        loop the order reverses: the EKF's chosen point keeps the ramp closest to its path
        (its low-pass state smooths the joint-rate commands the PI sees). The cell below
        checks these statements on the numbers above; at the paper's budget, `overact-pin
        compare` (or `reproduce --compare`) writes the same table into `results.json` and
        `report.md`.
        """),
    code("""
        import numpy as np

        from overact_pin.paper import PI_GAINS

        rows = {row["label"]: row for row in comparison.table()}
        ekf = rows.pop("ekf")
        assert all(r["best_max_deviation_deg"] < ekf["best_max_deviation_deg"]
                   for r in rows.values())
        assert all(r["hypervolume_deg_s"] > ekf["hypervolume_deg_s"] for r in rows.values())
        assert all(r["closed_loop_max_path_deviation_m"] > ekf["closed_loop_max_path_deviation_m"]
                   for r in rows.values())
        assert all(np.all(e.front < comparison.reference)  # one reference beyond every front
                   for e in comparison.entries)
        assert PI_GAINS == (6.56, 13.74) and suite.n_directions == 12
        assert comparison.entries[0].tuning.space.size == 16
        assert all(len(e.tuning.individuals) == 24 == 3 * 8 for e in comparison.entries)
        assert max(e.tuning.space.size for e in comparison.entries[1:]) <= 2
        print("checked:", ", ".join(rows), "vs ekf")
        """),
    md("""
        ## At full scale

        The paper's budget, with checkpoints, on two local processes:

        ```python
        tuning = tune_allocator(robot, ManeuverSuite(), generations=10, population=40,
                                workers=2, checkpoint="tuning.ckpt", resume=True)
        tuning.save("tuning")                      # tuning.json + tuning.npz
        ```

        or from a terminal, `overact-pin tune --out run --workers 2` (a `tuning.toml` sets the
        suite, the search space and the budget), then `overact-pin identify run`.
        """),
]

# ----------------------------------------------------------------------------- 04
NB04 = [
    md("""
        # 4. Identification of "allocator + robot" and the robust H∞ PI

        Once the allocator is tuned, the block "allocator + low-level controller + actuators"
        (subsystem A, paper Fig 1 and 3) is seen by the high-level controller as a transfer from
        $\\dot y_d$ to $\\dot y$. The paper identifies it as a coupled first-order model (§4,
        eq 10, Fig 7) and designs one PI for both axes by structured H∞ over the identified
        parameter box (§5, Fig 10–11). `spec/procedure.md` §5–6 states both precisely (and
        corrects the misprinted objective).

        This notebook runs the chain stage by stage: tuning (small budget, as in notebook 3),
        open loop, `identify`, `synthesize_pi`, and the paper's own controller checked with
        `evaluate_design`.
        """),
    setup_code("""
        from overact_pin import (
            ManeuverSuite,
            Robot,
            evaluate_open_loop,
            identify,
            synthesize_pi,
            tune_allocator,
        )
        from overact_pin.hinf import evaluate_design
        """),
    code("""
        robot = Robot.planar_3r()
        suite = ManeuverSuite(n_directions=12)
        tuning = tune_allocator(robot, suite, generations=4, population=16, rng=0)
        open_loop = evaluate_open_loop(robot, tuning.chosen, suite)
        open_loop_default = evaluate_open_loop(robot, "ekf", suite)
        print(f"chosen allocator: max deviation {open_loop.max_deviation_deg:.3g} deg, "
              f"mean time to saturation {open_loop.mean_time_to_saturation:.3g} s")
        """),
    md("""
        ## The model (paper eq 10, spec §5)

        $\\dot y = \\frac{1}{s} C_c (t_1 \\dot y_d - t_2 \\dot y)$ with
        $C_c = \\begin{bmatrix} 1 & c \\\\ c & 1 \\end{bmatrix}$: per axis a first order
        $t_1/(s + t_2)$ from $\\dot y_d$ to $\\dot y$ (static gain $t_1/t_2$, time constant
        $1/t_2$), the two axes coupled through $c$ (stable iff $|c| < 1$).

        Each manoeuvre is a step of $\\dot y_d$, so $(t_1, t_2, c)$ are fitted per direction,
        by least squares, in the direction-aligned frame (along-track, cross-track), on the
        part of the manoeuvre before the speed collapses at the workspace boundary (the fit
        window: until the along-track rate falls below 90 % of its running peak). Then, as in
        the paper (§4): nominal values = means over directions, the uncertainty box = their
        min and max, and $c_{max}$ = the coupling of the worst-deviation manoeuvre.
        """),
    code("""
        ident = identify(open_loop)
        print(ident.summary())
        """),
    md("""
        **Fig 8: the parameters per direction.** Their spread is the uncertainty the robust
        design must cover. For this allocator $t_1 \\approx t_2$ (static gain close to 1: the
        allocator delivers the commanded speed) and both are large: the EKF follows a step of
        $\\dot y_d$ within a few sampling periods, so "allocator + robot" is close to a pure
        integrator for the outer position loop.
        """),
    code("""
        ident.plot("params")
        """, figure=True),
    md("""
        **Fig 9: the worst-deviation manoeuvre**, measured against its own fit and against the
        nominal model with $c_{max}$ handed to the H∞ design. The cross-track rate is the
        coupling: it starts with the along-track rate (ratio $c$) and decays to zero. What the
        model cannot describe (the deceleration at the boundary, a reconfiguration near a
        singularity) lies beyond the dotted end of the fit window; `ident.worst_cross_peak`
        reports that manoeuvre's peak cross-track ratio over the whole run. Compare the decay
        of the cross-track rate: where the measured one fades more slowly than the model's,
        the model holds the initial coupling $c$ but not that slower mode; the robust design
        covers it only through its margin on the coupling constraint.
        """),
    code("""
        ident.plot("worst")
        """, figure=True),
    md("""
        **Tuned vs untuned.** The same identification on the untuned default allocator: the
        tuning narrows the box and lowers the coupling, i.e. it hands the high-level controller
        an easier, less uncertain plant. The identified model is a python-control `StateSpace`
        (`ident.model()`), e.g. for your own analyses.
        """),
    code("""
        ident_default = identify(open_loop_default)
        print(f"{'':10s} {'t1 box [1/s]':>18s} {'t2 box [1/s]':>18s} {'c_max':>7s} {'t1/t2':>6s}")
        for label, i in (("untuned", ident_default), ("tuned", ident)):
            print(f"{label:10s} [{i.t1_bounds[0]:7.2f}, {i.t1_bounds[1]:7.2f}] "
                  f"[{i.t2_bounds[0]:7.2f}, {i.t2_bounds[1]:7.2f}] {i.c_max:7.4f} "
                  f"{i.static_gain:6.3f}")
        model = ident.model()
        print("\\nnominal model: DC gain", np.round(model.dcgain(), 4).tolist(),
              " poles [rad/s]", np.round(model.poles().real, 2).tolist())
        """),
    md("""
        ## The robust PI (paper §5, spec §6)

        Per axis the outer loop sees $G(s) = t_1/(s(s + t_2))$ from the speed command to the
        position; one PI $K = k_p + k_i/s$ is used on both axes. The design problem:

        - **performance**: minimise $\\gamma = \\max_{box}\\|S/S_{des}\\|_\\infty$ with the
          template $S_{des} = s^2/(s^2 + 2\\xi\\omega_d s + \\omega_d^2)$, $\\xi = 0.7$,
          $\\omega_d = 3$ rad/s (the paper prints $T/S_{des}$, which is unbounded; spec §6);
        - **cross-coupling robustness** (the hard constraint): $\\max_{box}\\|T_c\\|_\\infty <
          1/c_{max}$, the small-gain condition for the coupling $c$ entering at the integrator;
        - for every $(t_1, t_2)$ of the box, closed loop stable.

        `synthesize_pi` solves it by multi-start nonsmooth optimisation on a frequency grid,
        then checks the result with exact H∞ norms (slycot) on a denser grid of the box.
        """),
    code("""
        design = synthesize_pi(ident.t1_bounds, ident.t2_bounds, ident.c_max)
        print(f"K(s) = {design.kp:.4g} + {design.ki:.4g}/s")
        print(f"worst ||S/S_des|| = {design.gamma_perf:.4f} at (t1, t2) = "
              f"{np.round(design.worst_perf_model, 2).tolist()}")
        print(f"worst ||T_c||     = {design.gamma_coupling:.4f} < 1/c_max = "
              f"{design.coupling_bound:.4g}  (margin {design.coupling_margin:.3g})")
        print("feasible:", design.feasible, " stable on every model:", design.stable)
        """),
    md("""
        **Fig 11**: $|S/S_{des}|$ and $|T_c|$ of realisations over the box against their
        bounds. $\\gamma$ close to 1 means the closed loop follows the template almost exactly:
        with a plant this close to an integrator, the PI sets the dynamics. The coupling bound
        $1/c_{max}$ is far above $\\|T_c\\|_\\infty$, so here the constraint is not active.
        """),
    code("""
        design.plot()
        """, figure=True),
    md("""
        ## The paper's controller, and when the coupling constraint bites

        The paper's synthesis (MATLAB structured H∞) gave $K = 6.56 + 13.74/s$ for
        $c_{max} = 0.66$ on a box it does not print. `evaluate_design` checks any gains on any
        box with the exact norms. On our box it is stable and meets the constraint; on a box of
        a *slower* allocator, $t_1, t_2 \\in [8, 12]$ (time constant ≈ 0.1 s, an assumption:
        the paper does not give its box), it violates $\\|T_c\\|_\\infty < 1/0.66$: there the
        coupling constraint is the hard one, as the paper says (§5), and the synthesis trades
        performance for it.
        """),
    code("""
        paper_gains = (6.56, 13.74)
        slow_box = ((8.0, 12.0), (8.0, 12.0))
        on_ours = evaluate_design(paper_gains, ident.t1_bounds, ident.t2_bounds, ident.c_max)
        on_slow = evaluate_design(paper_gains, *slow_box, c_max=0.66)
        ours_slow = synthesize_pi(*slow_box, c_max=0.66)
        rows = (("paper's K, our box", on_ours), ("paper's K, slow box", on_slow),
                ("synthesised, slow box", ours_slow))
        for label, d in rows:
            print(f"{label:22s} K = {d.kp:5.3g} + {d.ki:5.3g}/s  gamma = {d.gamma_perf:.3f}  "
                  f"||T_c|| = {d.gamma_coupling:.3f} (bound {d.coupling_bound:.3f})  "
                  f"feasible {d.feasible}")
        """),
    code("""
        # the claims above, checked: on our box the paper's K is stable and meets the
        # constraint; on the slow box (time constant 1/10 = 0.1 s) it violates it
        assert on_ours.feasible and np.all(on_ours.pole_real_max < 0)
        assert on_slow.gamma_coupling > on_slow.coupling_bound == 1 / 0.66
        assert 1 / np.mean(slow_box[1]) == 0.1
        """),
    code("""
        ours_slow.plot()
        """, figure=True),
    md("""
        **The price of coupling.** On the slow box, the best achievable $\\gamma$ as a function
        of $c_{max}$: below some coupling the constraint is inactive and the design is the
        unconstrained optimum; above it, the stronger the coupling the allocator leaves (a
        poorly tuned allocator, notebook 3), the lower the gains the small-gain constraint
        allows and the further the closed loop is from the template. This is the link between
        the first and the last stage of the procedure: the tuning of the allocator buys
        performance of the closed loop.
        """),
    code("""
        c_values = [0.2, 0.4, 0.5, 0.55, 0.6, 0.66, 0.7, 0.75]
        designs = [synthesize_pi(*slow_box, c_max=c) for c in c_values]
        fig, ax = plt.subplots(figsize=(6.5, 4), layout="constrained")
        ax.plot(c_values, [d.gamma_perf for d in designs], "o-", label="worst ||S/S_des||∞")
        ax.plot(c_values, [d.kp for d in designs], "s--", label="k_p [1/s]")
        ax.set(xlabel="c_max [-]", title="robust PI on t1, t2 ∈ [8, 12]: cost of the coupling")
        ax.grid(True, alpha=0.3)
        ax.legend()
        fig
        """, figure=True),
    md("""
        `synthesize_pi(..., structure="pid")` designs a filtered PID on the same problem, and
        `gamma_max=` turns the performance level into a hard requirement (raising
        `InfeasibleSpecification` with the best level reached when it cannot be met). From a
        terminal: `overact-pin design --t1 8 12 --t2 8 12 --cmax 0.66`.
        """),
]

# ----------------------------------------------------------------------------- 05
NB05 = [
    md("""
        # 5. Closed loop on the rigid-body dynamics

        The last stage of the procedure validates the design on the **true dynamics** (paper §5,
        Fig 12; `spec/procedure.md` §1 and §7): a robust PI designed as in notebook 4 and the
        tuned allocator, both sampled at $T_s = 0.01$ s with zero-order hold, drive
        Pinocchio's rigid-body dynamics through the low-level controller
        $\\tau = k_w \\hat M(q_m)(\\dot q_d - \\dot q_m) + \\hat C(q_m, \\dot q_m)$, integrated
        by scipy between samples. None of the design steps saw these dynamics: the allocator was
        tuned and identified on the kinematic model.

        ```
        y_d ─(+)─ K(z) ─ u_d ─ allocator ─ q̇_d ─[delay]─ low-level ─ τ ─ robot ─┬─ q, q̇
             (−)│                                                               │
                └─────────── y_m = h(q_m),  q_m = q + noise ◄───────────────────┘
        ```

        The paper's test: a ramp of slope 1 m/s along the direction of maximal open-loop
        deviation, closed loop against open loop ($u_d = \\dot y_{ref}$). Then three studies
        the paper announces as its next steps (§6): errors in the low-level controller's model,
        a pure delay, measurement noise, plus the low-level gain $k_w$.
        """),
    setup_code("""
        from overact_pin import (
            MeasurementNoise,
            Ramp,
            ReproduceConfig,
            Robot,
            make_allocator,
            reproduce,
            simulate_closed_loop,
        )
        """, third_party=("import control", "import numpy as np")),
    md("""
        ## Stages 1–4 in one call

        `reproduce` runs the whole procedure (tuning, open loop, identification, H∞ design,
        and this closed-loop test); `ReproduceConfig.fast()` is the reduced budget
        (3 generations × 12, 12 directions). `out=None` keeps everything in memory; with a
        folder it writes the figures, `results.json` and a `report.md` beside the paper's
        values, and resumes an interrupted run.
        """),
    code("""
        result = reproduce(ReproduceConfig.fast(), out=None)
        design, ident = result.design, result.identification
        print(f"K(s) = {design.kp:.4g} + {design.ki:.4g}/s on the box t1 in "
              f"{np.round(ident.t1_bounds, 1).tolist()}, t2 in "
              f"{np.round(ident.t2_bounds, 1).tolist()}, c_max = {ident.c_max:.3g}")
        print("stage wall times [s]:", {k: round(v, 2) for k, v in result.timings.items()})
        """),
    md("""
        **Fig 12.** The closed-loop output stays closer to the reference line than the open loop
        (left), and the deviation over time (right) shows where: the open loop inherits every
        transient of the allocator, the outer loop corrects it. The PI alone (no feed-forward,
        paper Fig 3/10) lags the ramp at the start, the integrator then catches up.
        """),
    code("""
        closed, opened = result.closed_loop, result.closed_loop_open
        print(f"max distance to the path: closed {closed.max_path_deviation * 1e3:.2f} mm, "
              f"open {opened.max_path_deviation * 1e3:.2f} mm")
        print(f"final tracking error:     closed {np.linalg.norm(closed.error[-1]) * 1e3:.1f} mm, "
              f"open {np.linalg.norm(opened.error[-1]) * 1e3:.1f} mm")
        assert closed.max_path_deviation < opened.max_path_deviation  # closer to the line
        closed.plot(open_loop=opened)
        """, figure=True),
    md("""
        ## The same run by hand

        `simulate_closed_loop(robot, allocator, controller, reference, duration, ...)`; the
        controller is a python-control system or a design with a `.controller` (the `PIDesign`
        itself), `None` for the open loop. A `Ramp` without origin starts at the initial
        output. A helper keeps the studies below short (a fresh allocator per run: it has
        state).
        """),
    code("""
        robot = Robot.planar_3r()
        chosen = result.tuning.chosen
        worst = result.open_loop.worst_direction
        ramp = Ramp(tuple(result.open_loop.directions[worst]), slope=1.0)
        duration = float(closed.t[-1])


        def run(controller=design, **options):
            return simulate_closed_loop(robot, make_allocator("ekf", robot, params=chosen),
                                        controller, ramp, duration, **options)


        again = run()
        print("the pipeline's run again:", again.max_path_deviation == closed.max_path_deviation)
        """),
    md("""
        ## Is the kinematic design model right? The low-level gain $k_w$

        The allocator was designed on $q_{k+1} = q_k + T_s\\dot q_d$, i.e. an infinitely fast
        joint-rate loop; the true one is the first-order lag $1/(1 + s/k_w)$ (spec §1). The
        three joint-motion models of the simulator separate the effects: `"kinematic"` (the
        design model), `"lag"` (the exact lag, closed form) and `"rigid"` (the full dynamics).
        "lag" and "rigid" agree: with an exact model the low-level controller does linearise
        the dynamics (paper §2). Against "kinematic", the lag alone adds deviation. Sweeping
        $k_w$ shows how fast the low-level loop must be for the kinematic assumption to hold.
        """),
    code("""
        models = {}
        for dynamics in ("kinematic", "lag", "rigid"):
            models[dynamics] = run(dynamics=dynamics).max_path_deviation
            print(f"{dynamics:10s} max path deviation {models[dynamics] * 1e3:6.2f} mm")
        # the text's claims: "lag" and "rigid" agree, the lag alone adds deviation
        assert abs(models["lag"] - models["rigid"]) < 0.01 * models["rigid"]
        assert models["lag"] > models["kinematic"]

        kws = [10.0, 20.0, 50.0, 100.0, 300.0]
        kw_closed = [run(kw=kw) for kw in kws]
        kw_open = [run(None, kw=kw) for kw in kws]
        assert np.all(np.diff([r.max_path_deviation for r in kw_closed]) < 0)  # faster: closer
        """),
    code("""
        fig, ax = plt.subplots(figsize=(6.5, 4), layout="constrained")
        ax.loglog(kws, [r.max_path_deviation * 1e3 for r in kw_closed], "o-", label="closed loop")
        ax.loglog(kws, [r.max_path_deviation * 1e3 for r in kw_open], "s--", label="open loop")
        ax.axvline(100.0, color="0.5", ls=":", label="spec §1 default k_w = 100 rad/s")
        ax.set(xlabel="k_w [rad/s]", ylabel="max distance to the path [mm]",
               title="the low-level loop's lag")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        fig
        """, figure=True),
    md("""
        ## Model error in the low-level controller

        The low-level controller computes $\\hat M$ and $\\hat C$ from its *model*; with
        `model_error=e` the model's link masses and inertias are $(1 + e)$ times the true ones.
        Then $\\ddot q = k_w M^{-1}\\hat M(\\dot q_d - \\dot q) + M^{-1}(\\hat C - C)$: a
        uniform error rescales $k_w$ (an over-estimated inertia makes the joint loop faster,
        an under-estimated one slower) and leaves a Coriolis residual; a per-link error also
        couples the joints through $M^{-1}\\hat M$. The table shows the same trend as the
        $k_w$ sweep above (under-estimated inertias are the harmful direction), and the outer
        loop keeps reducing the open loop's deviation although neither the identification nor
        the H∞ design knew about the error.
        """),
    code("""
        errors = {"exact": None, "-50 %": -0.5, "-25 %": -0.25, "+25 %": 0.25, "+50 %": 0.5,
                  "+100 %": 1.0, "per link (+50, -30, +20) %": [0.5, -0.3, 0.2]}
        print(f"{'model error':28s} {'closed [mm]':>12s} {'open [mm]':>10s}")
        by_error = {}
        for label, e in errors.items():
            c, o = run(model_error=e), run(None, model_error=e)
            by_error[label] = (c.max_path_deviation, o.max_path_deviation)
            print(f"{label:28s} {c.max_path_deviation * 1e3:12.2f} "
                  f"{o.max_path_deviation * 1e3:10.2f}")
        # the text's claims: under-estimated inertias harm, the outer loop still helps
        closed_dev = [by_error[k][0] for k in ("-50 %", "-25 %", "exact", "+25 %", "+50 %")]
        assert np.all(np.diff(closed_dev) < 0)
        assert all(c < o for c, o in by_error.values())
        """),
    md("""
        ## A pure delay between the allocator and the joints

        `delay` holds $\\dot q_d$ for a whole number of samples before the low-level controller
        receives it (communication, computation). Neither the identification nor the H∞ design
        contains a delay. The classical delay margin of the outer loop, computed from the
        identified nominal model with python-control, says how much delay the *outer loop*
        tolerates before instability; the simulation shows the path deviation growing long
        before that: each sample of delay is a sample during which joint rates computed for an
        old configuration drive the arm, on top of the $1/k_w$ lag. The paper's conclusion
        (§6) names delays as what the H∞ design must include next.
        """),
    code("""
        plant = control.tf([ident.t1_nominal], [1.0, ident.t2_nominal, 0.0])  # t1 / (s (s + t2))
        _, pm, _, wc = control.margin(design.controller * plant)
        delay_margin = np.radians(pm) / wc  # [s]
        print(f"outer loop: phase margin {pm:.1f} deg at {wc:.2f} rad/s -> delay margin "
              f"{delay_margin * 1e3:.0f} ms")

        delays = [0, 1, 2, 3, 5]                        # samples of Ts = 10 ms
        delay_closed = [run(delay=k * 0.01) for k in delays]
        delay_open = [run(None, delay=k * 0.01) for k in delays]
        for k, c, o in zip(delays, delay_closed, delay_open, strict=True):
            print(f"delay {k * 10:3d} ms: max path deviation closed "
                  f"{c.max_path_deviation * 1e3:6.2f} mm, "
                  f"open {o.max_path_deviation * 1e3:6.2f} mm")
        # the text's claim: the deviation grows with every sample, all within the delay margin
        assert np.all(np.diff([c.max_path_deviation for c in delay_closed]) > 0)
        assert max(delays) * 0.01 < delay_margin
        """),
    code("""
        fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
        for k, c in zip(delays, delay_closed, strict=True):
            ax.plot(c.t, c.path_deviation * 1e3, label=f"{k * 10} ms")
        ax.set(xlabel="t [s]", ylabel="distance to the path [mm]",
               title="closed loop with a pure delay on q̇_d")
        ax.grid(True, alpha=0.3)
        ax.legend(title="delay")
        fig
        """, figure=True),
    md("""
        ## Measurement noise, feed-forward and the paper's gains

        - **Noise** on the measured joints (`MeasurementNoise`, a new Gaussian draw each sample,
          seeded by `rng`): the path deviation hardly changes, but the *direction* deviation
          (the angle of each 1 cm output step) becomes noisy where the output barely moves at
          the start of the ramp: with noise, judge a run by its distance to the path.
        - **Feed-forward** (`feedforward=True`, $u_d = \\dot y_{ref} + K(y_d - y)$, not in the
          paper) removes the PI's start-up lag along the ramp.
        - **The paper's PI**, $6.56 + 13.74/s$, designed for its own (slower) allocator, on
          our tuned allocator: its higher gains track tighter here. Our H∞ design does not
          minimise the deviation, it matches the template $S_{des}$ ($\\omega_d = 3$ rad/s,
          notebook 4): the template is the designer's knob for a faster loop.
        """),
    code("""
        variants = {
            "designed PI": run(),
            "noise 1e-4 rad, 1e-3 rad/s": run(noise=MeasurementNoise(q_std=1e-4, qdot_std=1e-3),
                                              rng=0),
            "designed PI + feed-forward": run(feedforward=True),
            "paper's PI 6.56 + 13.74/s": run(control.tf([6.56, 13.74], [1.0, 0.0])),
            "open loop": run(None),
        }
        print(f"{'run':28s} {'path dev [mm]':>14s} {'direction dev [deg]':>20s} "
              f"{'final error [mm]':>17s}")
        for label, r in variants.items():
            final = np.linalg.norm(r.error[-1]) * 1e3
            print(f"{label:28s} {r.max_path_deviation * 1e3:14.2f} "
                  f"{r.max_direction_deviation_deg:20.2f} {final:17.1f}")

        # the claims of the list above, on these numbers
        pi, noisy = variants["designed PI"], variants["noise 1e-4 rad, 1e-3 rad/s"]
        ff, theirs = variants["designed PI + feed-forward"], variants["paper's PI 6.56 + 13.74/s"]
        assert abs(noisy.max_path_deviation - pi.max_path_deviation) < 0.05 * pi.max_path_deviation
        assert noisy.max_direction_deviation_deg > 10 * pi.max_direction_deviation_deg
        assert np.linalg.norm(ff.error[-1]) < np.linalg.norm(pi.error[-1]) / 2   # no lag
        assert theirs.max_path_deviation < pi.max_path_deviation                 # tighter
        assert 6.56 > design.kp and 13.74 > design.ki                            # higher gains
        """),
    md(VIEWER_NOTE),
    viewer_cell("robot", "closed"),
]

# ----------------------------------------------------------------------------- 06
NB06 = [
    md("""
        # 6. The procedure on your robot: a 7-DoF Panda

        Nothing in the procedure is specific to the planar arm: it needs a fixed-base robot, an
        end-effector frame and an output. Here the Franka Panda of `example-robot-data`
        (7 revolute joints) controls the **position** of its tool centre point in space
        ($m = 3$, four degrees of redundancy). The gripper's fingers do not move the TCP frame
        and are locked at neutral automatically. What changes with respect to the paper
        (`spec/procedure.md` §2–3, "for other robots"):

        - the manoeuvre directions sample the unit sphere (a deterministic Fibonacci sphere)
          instead of the circle;
        - there is no paper $q_0$: a well-conditioned configuration about half the reach from
          the base is chosen (`default_q0`);
        - the EKF's state has $2n + m = 17$ entries, so the full search space has
          $2(2n + m) = 34$ genes; the "tied" form keeps 6;
        - the coupling of the identified model is generalised to $m$ outputs
          ($C_c = I + c/(m-1)(\\mathbf{1}\\mathbf{1}^T - I)$, `identification` module).

        First the whole procedure in one call, then the same stage by stage.
        """),
    setup_code("""
        from overact_pin import (
            ManeuverSuite,
            Ramp,
            ReproduceConfig,
            Robot,
            RobotSpec,
            SearchSpace,
            UnknownName,
            available_allocators,
            evaluate_open_loop,
            identify,
            make_allocator,
            reproduce,
            simulate_closed_loop,
            synthesize_pi,
            tune_allocator,
        )
        from overact_pin.robot_spec import default_q0, workspace_radius
        """),
    code("""
        panda = Robot.from_example_robot_data("panda", "panda_hand_tcp", output="position")
        print(panda.summary())
        q0 = default_q0(panda)
        print("q0 [rad] =", q0.round(3))
        print("y(q0) [m] =", panda.output(q0).round(3), " base [m] =", panda.base_output)
        print(f"manipulability at q0: {panda.manipulability(q0):.3f} m^3")
        """),
    md("""
        **Reach.** The manoeuvres end at 99.5 % of the reach (spec §3). `robot.reach` is the
        sum of the link lengths, an upper bound the Panda never attains (its links have lateral
        offsets). `workspace_radius` maximises the distance the TCP can actually reach.
        """),
    code("""
        radius = workspace_radius(panda)
        print(f"chain length {panda.reach:.3f} m, reachable radius {radius:.3f} m")
        assert ManeuverSuite().saturation_fraction == 0.995  # 99.5 % of the reach (spec §3)
        assert radius < panda.reach  # the chain length is never attained
        """),
    md("""
        ## The whole procedure in one call

        `RobotSpec` describes the robot as plain data (the `[robot]` table of a config file);
        `ReproduceConfig.fast(robot=...)` is the reduced budget. The pipeline picks $q_0$ and
        the reachable radius for you.
        """),
    code("""
        spec = RobotSpec(example_robot_data="panda", ee_frame="panda_hand_tcp")
        result = reproduce(ReproduceConfig.fast(robot=spec), out=None)
        s = result.summary()
        print("open loop, chosen:", {k: s["open_loop"]["chosen"][k]
                                     for k in ("max_deviation_deg", "mean_time_to_saturation_s")})
        print("identification:", {k: np.round(s["identification"][k], 3).tolist()
                                  for k in ("t1_bounds_per_s", "t2_bounds_per_s", "c_max")})
        print(f"PI: K = {s['design']['kp']:.4g} + {s['design']['ki_per_s']:.4g}/s, gamma "
              f"{s['design']['gamma_perf']:.4f}")
        print("closed loop:", {k: round(s["closed_loop"][k], 4) for k in
                               ("max_path_deviation_closed_m", "max_path_deviation_open_m")})
        """),
    md("""
        The paper's figures for the Panda. Per-direction plots use the direction index (there
        is no angle on a sphere); paths are drawn in the first two output coordinates (x, y).
        """),
    code("""
        result.open_loop.plot()
        """, figure=True),
    code("""
        result.identification.plot("params")
        """, figure=True),
    code("""
        result.closed_loop.plot(open_loop=result.closed_loop_open)
        """, figure=True),
    md("""
        ## Stage by stage

        The same procedure with the individual functions, so that each stage can be changed.
        The one thing to get right for a robot like the Panda is the **reach** of the suite:
        with the chain length, no manoeuvre ever reaches the "saturation" radius, every time to
        saturation is the 10 s penalty, and the second tuning criterion carries no information.
        """),
    code("""
        naive = evaluate_open_loop(panda, "ekf", ManeuverSuite.for_robot(
            panda, q0, n_directions=12, reach=panda.reach))
        print(f"reach = chain length: {int(naive.reached.sum())}/{len(naive.reached)} manoeuvres "
              f"saturate, mean time {naive.mean_time_to_saturation:.1f} s")
        suite = ManeuverSuite.for_robot(panda, q0, n_directions=12, reach=radius)
        check = evaluate_open_loop(panda, "ekf", suite)
        print(f"reach = reachable radius: {int(check.reached.sum())}/{len(check.reached)} "
              f"saturate, mean time {check.mean_time_to_saturation:.2f} s")
        # the claim above: with the chain length none saturates, every time is the 10 s penalty
        assert naive.reached.sum() == 0 and np.all(naive.time_to_saturation == 10.0)
        assert check.reached.sum() > 0
        """),
    md("""
        **Stage 1: tuning** (paper §3), here in the tied form (6 genes) with the fast budget,
        and the classical allocators on the same suite for reference.
        """),
    code("""
        space = SearchSpace.default(panda, form="tied")
        tuning = tune_allocator(panda, suite, space, generations=3, population=12, rng=0)
        open_loop = evaluate_open_loop(panda, tuning.chosen, suite)
        print(f"{'EKF tuned (tied)':22s} max deviation {open_loop.max_deviation_deg:7.2f} deg, "
              f"mean time to saturation {open_loop.mean_time_to_saturation:.3f} s")
        for name in available_allocators():
            r = evaluate_open_loop(panda, name, suite)
            print(f"{name:22s} max deviation {r.max_deviation_deg:7.2f} deg, "
                  f"mean time to saturation {r.mean_time_to_saturation:.3f} s")
        """),
    code("""
        tuning.plot()
        """, figure=True),
    md("""
        **Stages 2 and 3: identification and robust PI** (paper §4–5). With $m = 3$ the
        cross-track rate is a vector; $c$ is its principal component relative to the
        along-track rate.
        """),
    code("""
        ident = identify(open_loop)
        print(ident.summary())
        design = synthesize_pi(ident.t1_bounds, ident.t2_bounds, ident.c_max)
        print(f"\\nK(s) = {design.kp:.4g} + {design.ki:.4g}/s, gamma {design.gamma_perf:.4f}, "
              f"||T_c|| {design.gamma_coupling:.4f} < {design.coupling_bound:.4g}")
        """),
    code("""
        ident.plot("worst")
        """, figure=True),
    md("""
        **Where the Panda deviates.** In Fig 9 above the cross-track rate stays small during
        the cruise and grows in the last samples before the saturation radius, where the arm
        stretches, the along-track speed collapses and the end effector slides along the
        workspace boundary; the classical allocators' deviations (table above) are of the same
        size. The fit window stops before that (it is the workspace limit, not the allocator's
        behaviour in its operating range), so $c_{max}$ from the fit is small while the peak
        cross-track ratio of the manoeuvre is large. The conservative alternative designs for
        the peak (in the pipeline: `ReproduceConfig.fast(design=DesignConfig(c_max="peak"))`,
        `DesignConfig` from `overact_pin.pipeline`). With an allocator this fast,
        $\\|T_c\\|_\\infty$ stays close to 1, far below $1/c_{max}$ for either value, and the
        two designs coincide (compare notebook 4's slow box, where the constraint bites).
        """),
    code("""
        peak = synthesize_pi(ident.t1_bounds, ident.t2_bounds, ident.worst_cross_peak)
        print(f"c_max = {ident.worst_cross_peak:.3f}: K(s) = {peak.kp:.4g} + {peak.ki:.4g}/s, "
              f"gamma {peak.gamma_perf:.4f}, ||T_c|| {peak.gamma_coupling:.4f} < "
              f"{peak.coupling_bound:.4g}")
        """),
    md("""
        **Stage 4: closed loop** on the Panda's rigid-body dynamics (gravity included: the
        low-level controller's $\\hat C$ compensates it), a 1 m/s ramp along the worst
        open-loop direction, for 90 % of that manoeuvre's open-loop time to saturation.
        """),
    code("""
        worst = open_loop.worst_direction
        ramp = Ramp(tuple(open_loop.directions[worst]), slope=1.0)
        duration = round(0.9 * float(open_loop.time_to_saturation[worst]), 2)
        runs = [simulate_closed_loop(panda, make_allocator("ekf", panda, params=tuning.chosen), K,
                                     ramp, duration, q0=q0) for K in (design, None)]
        closed, opened = runs
        print(f"direction {open_loop.directions[worst].round(3)}, {duration} s: max distance to "
              f"the path closed {closed.max_path_deviation * 1e3:.1f} mm, open "
              f"{opened.max_path_deviation * 1e3:.1f} mm")
        closed.plot(open_loop=opened)
        """, figure=True),
    md("""
        ## Your own URDF

        ```python
        robot = Robot.from_urdf("my_arm.urdf", "tool0", output="position")  # or "xy", or rows
        ```

        or, for the pipeline and the command line, a `[robot]` table in a TOML config:

        ```toml
        [robot]
        urdf = "my_arm.urdf"       # relative to the config file
        ee_frame = "tool0"
        output = "position"
        # q0 = [0.0, -0.5, ...]    # optional: else default_q0
        ```

        `overact-pin reproduce --config my_arm.toml --out run --fast`. A floating base or an
        unsupported joint type is rejected with `RobotModelError`, a missing file with
        `RobotFileNotFound`, and a wrong frame name with `UnknownName`, whose message lists the
        frames that exist:
        """),
    code("""
        try:
            Robot.from_example_robot_data("panda", "panda_tcp")
        except UnknownName as e:
            print(str(e)[:300], "...")
        """),
    md(VIEWER_NOTE),
    viewer_cell("panda", "closed"),
]

# ----------------------------------------------------------------------------- 07
NB07 = [
    md("""
        # 7. Structured H∞ beyond the paper's PI: `tune_structured`

        Stage 3 of the procedure (paper §5, `spec/procedure.md` §6) designs one PI by
        structured H∞ over the identified box of models, with the coupling between the axes
        handled by a small-gain bound. `overact_pin.structured.tune_structured` is the general
        tool behind it (`spec/structured-hinf.md`): fixed-structure blocks (gains, PI, PID,
        fixed-order transfer functions and state space) connected by signal name, many models,
        soft and hard requirements, a nonsmooth BFGS on the peak singular vectors, and every
        reported value certified by an exact H∞ norm on a denser model grid.

        This notebook states four problems with it: the paper's PI, a PID with a derivative
        filter on the same problem, a design on the coupled 2×2 model itself (no small-gain
        bound), and the delay margin of the designs, analysed and then required.
        """),
    setup_code("""
        from overact_pin.hinf.reference import synthesize_pi_reference
        from overact_pin.structured import (
            PI,
            PID,
            DelayMargin,
            ModelSet,
            Sensitivity,
            delay_margin,
            tune_structured,
        )
        from overact_pin.structured.paper import pi_problem, synthesize_pi_structured
        from overact_pin.structured.problem import StructuredProblem
        """, third_party=("import control", "import numpy as np")),
    md("""
        ## The paper's PI through the general tool

        `pi_problem` states the paper's problem (paper §5): per axis the plant
        $t_1/(s(s+t_2))$ on the box $t_1, t_2 \\in [8, 12]$, the soft requirement
        $\\|S/S_{des}\\|_\\infty$ (the template $S_{des} = s^2/(s^2 + 2\\xi\\omega_d s +
        \\omega_d^2)$, $\\xi = 0.7$, $\\omega_d = 3$ rad/s) and the hard small-gain
        requirement $\\|T_c\\|_\\infty \\le 1/c_{max}$ ($c_{max} = 0.66$). The general tool
        and the dedicated Nelder–Mead `synthesize_pi_reference` (which `synthesize_pi`, now
        a thin case of this tool, replaced) agree to three digits on the gains and to
        $10^{-5}$ on $\\gamma$ (the cell asserts it).
        """),
    code("""
        BOX, C_MAX = ((8.0, 12.0), (8.0, 12.0)), 0.66
        general = synthesize_pi_structured(*BOX, C_MAX)
        today = synthesize_pi_reference(*BOX, C_MAX)
        kp, ki = general.parameters["K.kp"], general.parameters["K.ki"]
        print(f"tune_structured: K = {kp:.4f} + {ki:.4f}/s, gamma {general.soft_value:.6f}, "
              f"worst ||T_c|| c_max = {general.value('coupling'):.6f} (<= 1)")
        print(f"reference:       K = {today.kp:.4f} + {today.ki:.4f}/s, "
              f"gamma {today.gamma_perf:.6f}")
        assert abs(kp / today.kp - 1) < 1e-3 and abs(ki / today.ki - 1) < 1e-3
        assert abs(general.soft_value - today.gamma_perf) < 1e-5 and general.feasible
        """),
    code("""
        general.plot()
        """, figure=True),
    md("""
        ## A PID with a derivative filter on the same problem

        The paper's conclusion asks for controllers with more degrees of freedom. Swapping the
        block is one line: $K(s) = k_p + k_i/s + k_d s/(t_f s + 1)$ with the filter time
        constant fixed at $t_f = 0.02$ s. The derivative action buys phase where the coupling
        constraint bites, and the worst-case $\\gamma$ drops well below the PI's (asserted:
        by more than half).
        """),
    code("""
        systems, reqs, kw = pi_problem(*BOX, C_MAX)
        pid_block = PID("K", "e", "u", kp=kp, ki=ki, kd=0.05, tf=0.02)
        pid = tune_structured([systems[0], systems[1], pid_block], reqs, n_starts=2, **kw)
        print("PID:", {k: round(v, 4) for k, v in pid.parameters.items()},
              f"gamma {pid.soft_value:.4f}, coupling {pid.value('coupling'):.4f} (<= 1)")
        assert pid.feasible and pid.soft_value < 0.5 * general.soft_value
        """),
    md("""
        ## Designing on the coupled 2×2 model

        The identified model is coupled (paper §4, eq 10): $\\dot y = t_1 C_c u - t_2 \\dot y$
        per axis with $C_c = [[1, c], [c, 1]]$. Instead of the small-gain bound, the coupling
        $c \\in [-c_{max}, c_{max}]$ can be a model dimension: two PIs (one per axis, tuned
        separately) against the MIMO sensitivity $\\|S/S_{des}\\|_\\infty$ at the outputs,
        on the 2×2×3 grid of $(t_1, t_2, c)$ vertices and $c = 0$, certified on a 7×7×7 grid.
        Then the small-gain PI above is evaluated on the same coupled models.
        """),
    code("""
        def coupled(t1, t2, c):
            Cc = np.array([[1.0, c], [c, 1.0]])
            A = np.block([[-t2 * np.eye(2), np.zeros((2, 2))], [np.eye(2), np.zeros((2, 2))]])
            B = np.vstack([t1 * Cc, np.zeros((2, 2))])
            C = np.hstack([np.zeros((2, 2)), np.eye(2)])
            return control.ss(A, B, C, np.zeros((2, 2)), inputs=["u1", "u2"],
                              outputs=["y1", "y2"])


        plants = ModelSet.grid(coupled, {"t1": BOX[0], "t2": BOX[1], "c": (-C_MAX, 0.0, C_MAX)},
                               points=None)
        errors = [control.summing_junction([f"r{k}", f"-y{k}"], f"e{k}") for k in (1, 2)]
        s = control.tf("s")
        template = Sensitivity(("y1", "y2"), max_gain=s**2 / (s**2 + 4.2 * s + 9))
        io = {"inputs": ["r1", "r2"], "points": ["y1", "y2"]}


        def two_pis(kp0, ki0):
            return [PI(f"K{k}", f"e{k}", f"u{k}", kp=kp0, ki=ki0) for k in (1, 2)]


        mimo = tune_structured([plants, *errors, *two_pis(kp, ki)], [template], n_starts=2, **io)
        check = StructuredProblem([plants, *errors, *two_pis(kp, ki)], [template], **io)
        small_gain_on_coupled = float(check.certify(check.initial).values.max())
        print("coupled design:", {k: round(v, 4) for k, v in mimo.parameters.items()})
        print(f"worst ||S/S_des|| on {mimo.values.shape[1]} coupled models: coupled design "
              f"{mimo.soft_value:.4f}, small-gain PI {small_gain_on_coupled:.4f}")
        assert mimo.feasible and mimo.values.shape[1] == 343
        assert mimo.soft_value < general.soft_value < small_gain_on_coupled
        """),
    md("""
        The small-gain design's $\\gamma$ is a per-axis number with the coupling as a bounded
        disturbance; on the coupled models themselves its MIMO $\\|S/S_{des}\\|_\\infty$ is
        larger than that $\\gamma$, while the design made on the coupled models is below it
        (both asserted above). The slow direction of $C_c$ (gain $1 - c_{max}$) is what the
        small-gain design does not see.

        ## Delay margin

        `delay_margin` gives, per certification model, the largest loop delay the design
        tolerates: $\\min_c PM_c/\\omega_c$ over the crossovers of $L = 1/S - 1$, evaluated on
        the exact closed loop (no Padé approximation). The cell checks it against
        python-control's `stability_margins` on the worst model.
        """),
    code("""
        for label, res in (("PI", general), ("PID", pid)):
            dm = delay_margin(res, "y")
            j = dm.worst_model
            t1, t2 = res.model_labels[j]["t1"], res.model_labels[j]["t2"]
            K = control.tf(res.blocks["K"])
            _, pm, _, _, wgc, _ = control.stability_margins(control.tf([t1], [1.0, t2, 0.0]) * K)
            assert abs(dm.delay[j] - np.radians(pm) / wgc) < 1e-8 * dm.delay[j]
            print(f"{label}: delay margin {dm.delay[j] * 1e3:.1f} ms at t1 = {t1:g}, t2 = {t2:g} "
                  f"(crossover {dm.crossover[j]:.3f} rad/s, phase margin "
                  f"{dm.phase_margin[j]:.1f} deg)")
        """),
    md("""
        ## A delay-margin requirement

        The margin can also be demanded. `DelayMargin("y", min_delay=D, hard=True)` is a hard
        requirement, frequency-exact like the analysis above: its value is $D/DM$ on every
        model, so it holds when it is at most 1. Here the paper's PI problem is tuned again
        with $D$ a quarter above the margin the PI design has on its worst model; the cell
        asserts that the requirement binds (the tuned margin is $D$ to $10^{-3}$), checks the
        worst model against python-control's `stability_margins`, and prints what the margin
        costs in $\\gamma$.
        """),
    code("""
        D = 1.25 * float(delay_margin(general, "y").delay.min())
        systems, reqs, kw = pi_problem(*BOX, C_MAX)
        slow = tune_structured(list(systems), [*reqs, DelayMargin("y", min_delay=D, hard=True)],
                               n_starts=2, **kw)
        dm = delay_margin(slow, "y")
        j = dm.worst_model
        t1, t2 = slow.model_labels[j]["t1"], slow.model_labels[j]["t2"]
        K = control.tf(slow.blocks["K"])
        _, pm, _, _, wgc, _ = control.stability_margins(control.tf([t1], [1.0, t2, 0.0]) * K)
        assert slow.feasible and dm.delay.min() >= D * (1 - 1e-9)
        assert abs(dm.delay.min() / D - 1) < 1e-3  # it binds
        assert abs(dm.delay[j] - np.radians(pm) / wgc) < 1e-8 * dm.delay[j]
        assert slow.soft_value > general.soft_value  # the margin has a price
        print(f"required delay margin {D * 1e3:.1f} ms: K = {slow.parameters['K.kp']:.4f} + "
              f"{slow.parameters['K.ki']:.4f}/s, worst delay margin {dm.delay.min() * 1e3:.1f} ms, "
              f"gamma {slow.soft_value:.4f} (without the requirement {general.soft_value:.4f})")
        """),
]

# ----------------------------------------------------------------------------- 08
NB08 = [
    md("""
        # 8. The procedure on a control-moment-gyro cluster, and a spacecraft slewing on it

        The paper's allocator was built "to be computed in real time in space applications";
        here is the textbook over-actuated aerospace system (`spec/cmg.md`): four
        single-gimbal control moment gyros on the faces of a pyramid (skew angle β = 54.73°).
        The allocator sees the four gimbal angles δ (n = 4) and the output is the rotors'
        angular momentum h(δ) ∈ R³ (m = 3) [N·m·s], computed from Pinocchio's frame
        placements of the URDF `urdf/cmg_pyramid.urdf`. The whole procedure of the paper runs
        on it — genetic tuning of the EKF allocator (paper §3), identification of "allocator
        + gimbal loops" (paper §4), a robust controller by structured H∞ (paper §5) — and the
        closed loop is a spacecraft (a 100 kg bus carrying the cluster, one free-flying
        multibody model with the gyroscopic couplings of the spinning rotors) slewing.
        """),
    setup_code("""
        from overact_pin import ReproduceConfig, Robot, RobotSpec, reproduce
        from overact_pin.kinematic import simulate_kinematic
        from overact_pin.systems import cmg
        """),
    md("""
        ## The cluster as a `Robot`

        `Robot.cmg_pyramid()` locks the rotor joints (their angle does not change h) and
        outputs h(δ). Its value, Jacobian and Hessian come from Pinocchio's model; Wie's closed
        form (`overact_pin.systems.cmg`) is only the check. At δ = 0 the momentum is zero; the
        envelope (the largest momentum in a direction) is 2 h0 (1 + cos β) along ±x, ±y and
        4 h0 sin β along ±z.
        """),
    code("""
        robot = Robot.cmg_pyramid()
        rng = np.random.default_rng(0)
        Q = rng.uniform(-np.pi, np.pi, (1000, 4))
        Y, J, H = robot.kinematics_batch(Q)
        err = max(np.abs(Y - cmg.momentum(Q)).max(), np.abs(J - cmg.momentum_jacobian(Q)).max(),
                  np.abs(H - cmg.momentum_hessian(Q)).max())
        print(f"n = {robot.n}, m = {robot.m}; largest difference to the closed form at 1000 "
              f"random angles: {err:.1e}")
        print({k: round(v, 4) for k, v in cmg.envelope_axes().items()})
        assert err < 1e-12
        """),
    md("""
        ## An internal singularity: the pseudo-inverse is stuck, the EKF and SR dither leave

        At δ = (−90°, 0, 90°, 0) every torque axis is orthogonal to x: no gimbal rate changes h
        along x, and no null motion leaves the configuration (an *elliptic* singularity). Asked
        for ḣ = 1 N·m along x for 1 s (kinematic model, Ts = 0.01 s), the pseudo-inverse
        commands nothing; the singularity-robust inverse with dither (Wie, Bailey & Heiberg)
        and the EKF (its κ pseudo-measurement, paper §3) accept a torque error and move away.
        """),
    code("""
        d0 = np.deg2rad([-90.0, 0.0, 90.0, 0.0])
        print(cmg.classify(d0).kind, "singularity, det AAᵀ =", f"{cmg.classify(d0).det:.1e}")
        moved = {}
        for name in ("pinv", "sr_dither", "ekf"):
            run = simulate_kinematic(robot, name, d0, ydot_d_fn=np.array([1.0, 0.0, 0.0]),
                                     duration=1.0)
            moved[name] = (np.abs(run.q[-1] - d0).max(), run.y[-1, 0] - run.y[0, 0])
            print(f"{name:9s}: largest gimbal motion {moved[name][0]:.3f} rad, "
                  f"h_x gained {moved[name][1]:.3f} N·m·s of 1 commanded")
        assert moved["pinv"][0] < 1e-12 and moved["sr_dither"][0] > 0.1 and moved["ekf"][0] > 0.1
        """),
    md("""
        ## The whole procedure: `reproduce` on the cluster

        `RobotSpec(builtin="cmg_pyramid")` (or `overact-pin reproduce --robot cmg_pyramid`)
        runs the stages: the EKF tuned by NSGA-II on the manoeuvre suite in 3-D (directions
        spread on the sphere), from δ = 0; the tuned allocator driving the gimbal rate loops
        of the free-flying spacecraft, identified with the coupled first-order model
        (m = 3); the attitude PD designed over that box; and the slews. A reduced budget here
        (3 generations × 12 individuals, 12 directions); `reproduce.toml` of a run folder
        records every setting.
        """),
    code("""
        result = reproduce(ReproduceConfig.fast(robot=RobotSpec(builtin="cmg_pyramid")),
                           out=None)
        s = result.summary()
        o = s["open_loop"]
        print(f"chosen EKF: max deviation {o['chosen']['max_deviation_deg']:.2f}° (untuned "
              f"default {o['untuned_default']['max_deviation_deg']:.2f}°), mean time to "
              f"saturation {o['chosen']['mean_time_to_saturation_s']:.3f} s")
        """),
    code("""
        result.tuning.plot()
        """, figure=True),
    md("""
        ## Identification and the attitude design (paper §4–5)

        Steps of the demanded momentum rate ḣ_d through the tuned EKF, the gimbal rate loops
        (k_w = 100/s) and the multibody dynamics, fitted with the coupled model; then one PD
        for the three axes (gains scaled by each axis' inertia) by `tune_structured` over the
        identified box and a ±20 % inertia range: the ideal PD loop's sensitivity as template,
        the paper's small-gain coupling constraint and 6 dB / 45° disk margins (hard
        requirements: a value ≤ 1 meets them).
        """),
    code("""
        print(result.identification.summary())
        print(result.design.describe())
        assert result.design.feasible
        """),
    code("""
        result.design.plot()
        """, figure=True),
    md("""
        ## The slews: EKF, pseudo-inverse and SR dither side by side (paper Fig 12)

        Rest-to-rest slews of the spacecraft with the designed PD, the steering law turning
        ḣ_d = −τ_d − ω × h into gimbal rates (limited to 2 rad/s), the package's Dormand–Prince
        integrating bus, gimbals and rotors at Ts = 10 ms. The 30° slew from δ = 0 keeps far
        from singularities; the second starts on the elliptic singularity above, its first
        demand along the lost direction x: the pseudo-inverse stalls at the rate limit, the
        laws that accept a torque error complete it.
        """),
    code("""
        for name, cmp in result.slews.items():
            print(name)
            print(cmp.table())
        rows = {r["steering"]: r for r in result.slews["singular_slew"].rows()}
        assert not rows["pinv"]["completed"] and rows["pinv"]["saturation_fraction"] > 0.95
        assert rows["sr_dither"]["completed"] and rows["ekf"]["completed"]
        """),
    code("""
        result.slews["singular_slew"].plot()
        """, figure=True),
    md("""
        ### Watching it slew (Meshcat)

        `overact_pin.viewer.show_cluster` plays a slew — the bus turning, the gimbals and
        their rotors, and the rotor momentum as an arrow — in a browser page served locally.
        The cell below runs only when `OVERACT_PIN_VIEWER` is set; from a terminal,
        `overact-pin view RUN_DIR --result singular_slew_ekf` plays a saved slew of a
        `reproduce --robot cmg_pyramid` folder.
        """),
    code("""
        import os

        if os.environ.get("OVERACT_PIN_VIEWER"):
            from overact_pin.viewer import show_cluster

            viewer = show_cluster(result.slews["singular_slew"].result("ekf"))
            print(viewer.url)
        """),
]

NOTEBOOKS: dict[str, list[nbformat.NotebookNode]] = {
    "01_robot_model": NB01,
    "02_allocators": NB02,
    "03_tuning": NB03,
    "04_identification_and_hinf": NB04,
    "05_closed_loop": NB05,
    "06_your_robot": NB06,
    "07_structured_hinf": NB07,
    "08_cmg_cluster": NB08,
}


def build(name: str) -> str:
    """Return the JSON text of notebook ``name`` (outputs stripped, deterministic cell ids)."""
    cells = [nbformat.from_dict(dict(c)) for c in NOTEBOOKS[name]]
    for i, cell in enumerate(cells):
        cell["id"] = f"{name[:2]}-{i:02d}"
        if cell.cell_type == "code":
            cell["outputs"] = []
            cell["execution_count"] = None
    nb = new_notebook(cells=cells, metadata={
        "kernelspec": KERNELSPEC,
        "language_info": {"name": "python", "pygments_lexer": "ipython3"},
    })
    nbformat.validate(nb)
    return nbformat.writes(nb) + "\n"


def main(argv: list[str]) -> int:
    """Write (or with ``--check`` compare) every notebook; return the exit code."""
    check = "--check" in argv
    stale = []
    for name in NOTEBOOKS:
        path = HERE / f"{name}.ipynb"
        text = build(name)
        if check:
            if not path.exists() or path.read_text(encoding="utf-8") != text:
                stale.append(path.name)
        else:
            path.write_text(text, encoding="utf-8")
    if stale:
        print("out of date (run python notebooks/_build.py):", ", ".join(stale))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
