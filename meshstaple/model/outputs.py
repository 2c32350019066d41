r"""The registry of model outputs: what each is, which stage makes it, how it is drawn.

Every layer that names outputs reads this table: the config validates
``model.outputs`` against it, the pipeline runs the stages an output needs,
the sweep store makes one column per output and the plots take their labels
from it. Adding an output is one :class:`Output` entry here plus the code of
its stage.

Stages, in the order they run (each needs the ones before it):

``v_ex``
    Eq. 1, the excluded-volume Monte Carlo; Eqs. 2-4 follow from it.
``throw``
    Eq. 5, placements on the :math:`R_{ex}` sphere and throws.
``engage``
    Eq. 6, reciprocal net crossings at contact.
``bounce``
    Eq. 7, the trap test of a bounce from an engaged contact.

Outside that chain, the ``pickup`` stage: the virtual pick-up test of
Sec. 2 (:mod:`meshstaple.bundle`), bundles poured, linked and lifted. Its
outputs need none of the stages above and are made by ``meshstaple
pickup`` and ``meshstaple sweep`` (the bundle layer sits above the model),
from the config's ``pickup:`` section; ``meshstaple run`` refuses them.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Output", "REGISTRY", "OUTPUTS", "MODEL_OUTPUTS", "PICKUP_OUTPUTS", "STAGES", "PICKUP", "TBT_OUTPUTS",
           "needed_stages"]

STAGES = ("v_ex", "throw", "engage", "bounce")
PICKUP = "pickup"


@dataclass(frozen=True)
class Output:
    """One model output.

    Attributes
    ----------
    name : str
        The config's word for it (``model.outputs``).
    stage : str
        The last stage it needs (one of :data:`STAGES`).
    equation : str
        The paper's equation that defines it.
    symbol : str
        The paper's symbol, as matplotlib mathtext.
    label : str
        Axis label for plots.
    unit : str
        ``length^3``, ``length`` or ``1`` (nondimensional).
    ratios : tuple of (str, str)
        For outputs estimated from the throw-bounce-tangle columns
        (:data:`meshstaple._kernels.tbt.COLUMNS`): the estimate is the product
        of these ratios of column means, numerator over denominator, with a
        delta-method error. Empty for outputs computed otherwise.
    """

    name: str
    stage: str
    equation: str
    symbol: str
    label: str
    unit: str = "1"
    ratios: tuple[tuple[str, str], ...] = ()


REGISTRY: dict[str, Output] = {o.name: o for o in (
    Output("v_ex", "v_ex", "1", r"$V_{ex}$", r"$V_{ex}/l^3$", "length^3"),
    Output("phi", "v_ex", "3", r"$\phi$", r"$\phi$"),
    Output("pf", "v_ex", "2", "PF", "PF"),
    Output("r_ex", "v_ex", "4", r"$R_{ex}$", r"$R_{ex}/l$", "length"),
    # p_v = <Omega_v / 4 pi>; p_e = p_v <Omega_e / Omega_v> over the directors;
    # p_et = <Omega_t / Omega_b> over engaged directors; p_t = p_e p_et.
    Output("p_v", "throw", "5", r"$p_v$", r"visibility $p_v$", ratios=(("hit", "accepted"),)),
    Output("p_e", "engage", "6", r"$p_e$", r"engagement $p_e$",
           ratios=(("hit", "accepted"), ("engaged", "directed"))),
    Output("p_et", "bounce", "7", r"$p_{et}$", r"engaged $\to$ entangled $p_{et}$", ratios=(("trapped", "engaged"),)),
    Output("p_t", "bounce", "8", r"$p_t$", r"entanglement $p_t$",
           ratios=(("hit", "accepted"), ("trapped", "directed"))),
    Output("phi_t", "bounce", "9", r"$\phi_t$", r"entanglement density $\phi_t$"),
    # the virtual pick-up test (Sec. 2), means over pickup.bundles bundles
    Output("pickup_fraction", PICKUP, "Sec. 2", r"$f_{pick}$", "picked-up fraction"),
    Output("pickup_phi", PICKUP, "3", r"$\phi_{bundle}$", r"bundle density $\phi$ (by its height)"),
    Output("pickup_degree", PICKUP, "Sec. 3", r"$k_{hang}$", "mean hangs-from degree"),
    Output("pickup_cluster", PICKUP, "Sec. 3", r"$s_{max}/N$", "largest hangs-from cluster / N"),
)}

OUTPUTS: tuple[str, ...] = tuple(REGISTRY)
MODEL_OUTPUTS: tuple[str, ...] = tuple(n for n, o in REGISTRY.items() if o.stage in STAGES)
PICKUP_OUTPUTS: tuple[str, ...] = tuple(n for n, o in REGISTRY.items() if o.stage == PICKUP)
TBT_OUTPUTS: tuple[str, ...] = tuple(n for n, o in REGISTRY.items() if o.stage in STAGES[1:])


def needed_stages(outputs) -> dict[str, bool]:
    """Which stages a set of outputs needs: ``{stage: bool}`` over :data:`STAGES`.

    A stage is needed when some output's stage is it or a later one; the
    ``pickup`` outputs need none of them.
    """
    last = max((STAGES.index(REGISTRY[o].stage) for o in outputs if REGISTRY[o].stage in STAGES), default=-1)
    return {s: i <= last for i, s in enumerate(STAGES)}
