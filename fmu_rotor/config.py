"""Model choice: the ``paper`` model, the ``vibration`` model and each sub-model alone.

One frozen dataclass, :class:`ModelConfig`, carries every switch; the named models are
:data:`MODELS`.  The ``paper`` model (uniform Glauert inflow, quasi-steady airloads, exact
closed-form span integration, rigid blades) runs on :mod:`fmu_rotor.kernel` and keeps every
number of the paper reproduction; every other configuration runs on the station-based kernel
:mod:`fmu_rotor.station.kernel`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

INFLOW_MODELS = ("uniform", "pitt-peters", "peters-he")


@dataclass(frozen=True)
class ModelConfig:
    """Switches of the rotor model.

    Attributes
    ----------
    name : str
        Label (``paper``, ``vibration``, or a sub-model name).
    inflow : str
        ``uniform`` (Glauert momentum theory at the trimmed thrust), ``pitt-peters`` (3-state
        dynamic inflow) or ``peters-he`` (finite-state dynamic wake, harmonics up to
        ``inflow_harmonics``).
    inflow_harmonics : int
        Highest harmonic of the Peters-He model.  The ``vibration`` model uses 1: the
        finite-state model holds the blade-frame harmonics 0 and 1 and the wake the rest
        (docs/model.md, "The consistent inflow split"; harmonics 2 or 3 from the
        finite-state model instead of the wake change the 4/rev loads by up to 28 %: a
        model-form difference, not a resolution).
    inflow_radial_power : int or None
        Highest power of r/R in the Peters-He shapes (n <= power + 1); None: equal to
        ``inflow_harmonics`` (the standard "highest power" truncation).  The ``vibration``
        model uses 9 (15 states): 11 changes its 4/rev eq.-10 force and root shear by at
        most 1.5 % at 20-100 kt, 7 by up to 4 %.
    wake : bool
        Add the prescribed tip-vortex wake (blade-vortex interaction inflow).
    unsteady : bool
        Indicial circulatory lag and apparent mass of the airfoil (and the flap's circulatory
        lift through the same lag).
    compressible : bool
        Prandtl-Glauert lift slope and indicial time scale.
    stations : tuple of int
        Gauss-Legendre points on [e_air, R1], on the flap [R1, R2] and on [R2, R].  12/4/10:
        in the ``vibration`` model 30/10/25 stations change the 4/rev eq.-10 force and root
        shear by at most 3.4 % at 20-100 kt (100 kt root shear; with the tip-vortex strength
        averaged over r > R/2 the change was erratic, up to 7 %: ``wake_strength_span``).
    wake_turns : float
        Length of the prescribed wake in revolutions; 8: 16 change the ``vibration`` model's
        4/rev loads by 0.1 %.
    wake_azimuths : int
        Azimuth points per revolution of the wake (divides the steps per revolution); 64: 128
        (with 128 steps per revolution) change the ``vibration`` model's 4/rev loads by at
        most 1.9 %.
    wake_updates_per_rev : int
        How often the wake's inflow table is recomputed from the tip-vortex strengths of the
        last revolution: 4, at every blade passage (the default), or 2 or 1.  Once per
        revolution breaks the four-blade symmetry: the rotor's response to a flap change then
        depends on where in the revolution it comes, by up to 57 % of the hub-Fz couplings at
        80 kt (their step responses for steps half a revolution apart), so that no linear
        model fits them better than 69-76 %; at every blade passage steps a quarter
        revolution apart give the same response and the spread within a passage is 3.5-4.9 %
        (docs/model.md, "Identifying the vibration model").  On the trimmed periodic orbit
        the table is the same whenever it is computed.
    wake_release_rbar : float
        Release radius of the tip vortices (R).  At the tip, 1.0, so that every span station is
        inboard of its blade's vortex: with the release inboard of the outermost stations
        (0.98 R against a station at 0.995 R) those stations sit just outside the ring of
        tip-vortex filaments, see its upwash, lift more, strengthen the vortex and the loop
        runs away (measured: the strength grew 12-fold in eight revolutions at 40 kt).
    wake_core_chords : float
        Initial Vatistas core radius of the tip vortices in chords (grows with age).
    wake_strength_span : str
        Span over which the bound circulation is averaged for the tip-vortex strength:
        ``half`` (r > R/2, the first version) or ``outboard`` ([R1, R], the flap and the
        outboard piece: the average is then an exact Gauss sum for any station count, while
        R/2 falls between stations and the included span jumps by up to 4 % as stations are
        added).  ``outboard`` also lies closer to Beddoes' peak bound circulation (the strength
        a rolled-up tip vortex takes) while still averaging 14 stations, so that no single
        station under a close blade-vortex passage sets it.
    inflow_forcing : str
        Forcing of the finite-state inflow: ``passage`` (the blade loads averaged over the
        last blade passage, a quarter revolution: the rotor-average disc loading of the
        actuator-disc theory, without the blade-passage harmonics, the fixed-frame multiples
        of 4/rev, which the vortex wake and the section theory hold; the samples are part of
        the wake state ``G``) or ``instantaneous`` (the four blades' loads at their azimuths
        at every instant, the first version).
    wake_split : str
        How the wake's inflow table and the smooth model (uniform or finite-state) share the
        inflow.  ``harmonics``: the table loses its blade-frame harmonics 0..N at every
        station, which the smooth model supplies; with ``passage`` forcing the finite-state
        model has no others on the periodic orbit, so each blade sees the smooth model's
        harmonics 0..N and the wake's above N, each once (docs/model.md, "The consistent
        inflow split").  ``shapes``: the table minus its least-squares fit by the smooth
        model's functions (the first version; radial structure beyond the shapes and the
        finite-state model's blade-passage response stay on top of the wake's).
    wake_split_harmonic : int or None
        N of the ``harmonics`` split; None: the smooth model's highest harmonic (0 for
        uniform inflow, 1 for Pitt-Peters, ``inflow_harmonics`` for Peters-He).
    wake_near_cutoff_rad : float
        The blade's own tip vortex younger than this is left out: its near field belongs to
        the blade's near wake (lift deficiency, tip loss), which a tip-vortex line released
        inboard of the outermost stations turns into a runaway upwash-lift feedback (measured:
        the tip-vortex strength grew 12-fold in five revolutions at 100 kt with no cut-off).
    blade : str
        ``rigid`` (the hinge chain of the paper model) or ``elastic`` (the hinge chain plus
        the elastic modes of the blade outboard of the pitch bearing,
        :mod:`fmu_rotor.structure.elastic`).
    elastic_modes : tuple of int
        Flap, lag and torsion modes of the elastic blade.  4/2/1 by default: the fourth
        clamped flap mode (9.7/rev, close to the clamped torsion mode at 10.0/rev and coupled
        with it through the offset centre of mass) carries elastic twist; without it the 4/rev
        loads of the ``vibration`` model were 26 % off, with 5 or 6 flap modes they change by
        at most 2 %.  The second torsion mode (12.9/rev on the hinged blade) projects to
        41/rev on the clamped mode set, beyond RK4's stability limit of 28.8/rev at 64 steps
        per revolution: (4, 2, 2) needs at least 92 steps per revolution (128: the 4/rev
        loads change by at most 3.3 %; (5, 3, 2) at 256 steps by at most 4.2 %).
    exact_quadrature : bool
        With every other switch off, use the paper kernel's exact piecewise-polynomial span
        integration (True) or the station quadrature (False: measures the quadrature alone).
    """

    name: str = "paper"
    inflow: str = "uniform"
    inflow_harmonics: int = 4
    inflow_radial_power: int | None = None
    wake: bool = False
    unsteady: bool = False
    compressible: bool = False
    stations: tuple[int, int, int] = (12, 4, 10)
    wake_turns: float = 8.0
    wake_azimuths: int = 64
    wake_updates_per_rev: int = 4
    wake_release_rbar: float = 1.0
    wake_core_chords: float = 0.1
    wake_near_cutoff_rad: float = 0.5235987755982988  # 30 deg
    wake_strength_span: str = "outboard"
    inflow_forcing: str = "passage"
    wake_split: str = "harmonics"
    wake_split_harmonic: int | None = None
    blade: str = "rigid"
    elastic_modes: tuple[int, int, int] = (4, 2, 1)
    exact_quadrature: bool = True

    def __post_init__(self):
        if self.inflow not in INFLOW_MODELS:
            raise ValueError(f"inflow: must be one of {', '.join(INFLOW_MODELS)}, got "
                             f"{self.inflow!r}")
        if not (isinstance(self.inflow_harmonics, int) and 1 <= self.inflow_harmonics <= 8):
            raise ValueError(f"inflow_harmonics: must be an integer 1..8, got "
                             f"{self.inflow_harmonics!r}")
        if self.inflow_radial_power is not None and not (
                isinstance(self.inflow_radial_power, int)
                and self.inflow_harmonics <= self.inflow_radial_power <= 16):
            raise ValueError(f"inflow_radial_power: must be None or an integer from "
                             f"inflow_harmonics to 16, got {self.inflow_radial_power!r}")
        if len(self.stations) != 3 or any(int(n) != n or n < 1 for n in self.stations):
            raise ValueError(f"stations: three positive integers, got {self.stations!r}")
        if not self.wake_turns > 0.0:
            raise ValueError(f"wake_turns: must be > 0, got {self.wake_turns!r}")
        if self.blade not in ("rigid", "elastic"):
            raise ValueError(f"blade: must be rigid or elastic, got {self.blade!r}")
        if len(self.elastic_modes) != 3 or any(int(n) != n or n < 0 for n in self.elastic_modes):
            raise ValueError(f"elastic_modes: three non-negative integers (flap, lag, torsion), "
                             f"got {self.elastic_modes!r}")
        if self.wake_strength_span not in ("half", "outboard"):
            raise ValueError(f"wake_strength_span: must be half or outboard, got "
                             f"{self.wake_strength_span!r}")
        if self.inflow_forcing not in ("passage", "instantaneous"):
            raise ValueError(f"inflow_forcing: must be passage or instantaneous, got "
                             f"{self.inflow_forcing!r}")
        if self.wake_split not in ("harmonics", "shapes"):
            raise ValueError(f"wake_split: must be harmonics or shapes, got "
                             f"{self.wake_split!r}")
        if self.wake_split_harmonic is not None and not (
                isinstance(self.wake_split_harmonic, int) and 0 <= self.wake_split_harmonic
                and 2 * self.wake_split_harmonic + 1 < self.wake_azimuths):
            raise ValueError(f"wake_split_harmonic: must be an integer >= 0 below "
                             f"wake_azimuths / 2, got {self.wake_split_harmonic!r}")
        if self.wake_updates_per_rev not in (1, 2, 4):
            raise ValueError(f"wake_updates_per_rev: must be 1, 2 or 4, got "
                             f"{self.wake_updates_per_rev!r}")
        if self.wake_azimuths % 4 or self.wake_azimuths < 8:
            raise ValueError(f"wake_azimuths: a multiple of 4, >= 8, got {self.wake_azimuths!r}")

    @property
    def split_harmonic(self) -> int:
        """N of the ``harmonics`` split (``wake_split_harmonic`` or the smooth model's
        highest harmonic)."""
        if self.wake_split_harmonic is not None:
            return self.wake_split_harmonic
        return {"uniform": 0, "pitt-peters": 1}.get(self.inflow, self.inflow_harmonics)

    @property
    def is_paper(self) -> bool:
        """True when this is the paper model (exact closed-form kernel)."""
        return (self.inflow == "uniform" and self.exact_quadrature and self.blade == "rigid"
                and not (self.wake or self.unsteady or self.compressible))

    def to_json(self) -> dict:
        """Plain dict (JSON) of every switch."""
        d = asdict(self)
        d["stations"] = list(self.stations)
        d["elastic_modes"] = list(self.elastic_modes)
        return d


PAPER = ModelConfig()
VIBRATION = ModelConfig(name="vibration", inflow="peters-he", inflow_harmonics=1,
                        inflow_radial_power=9, wake=True, unsteady=True, compressible=True,
                        blade="elastic")
#: The ``vibration`` model before the consistent inflow split (issue 25): 15-state Peters-He
#: forced by the instantaneous blade loads, the wake table minus its fit by the Peters-He
#: shapes, the tip-vortex strength averaged over r > R/2, 3/2/1 elastic modes, the wake table
#: recomputed once per revolution.  Kept to measure against; its 4/rev loads do not converge
#: with the Peters-He harmonics.
VIBRATION_V1 = replace(VIBRATION, name="vibration-v1", inflow_harmonics=4,
                       inflow_radial_power=None, inflow_forcing="instantaneous",
                       wake_split="shapes", wake_strength_span="half", elastic_modes=(3, 2, 1),
                       wake_updates_per_rev=1)

#: Named models: the two models and each sub-model of ``vibration`` alone (on the paper model).
MODELS = {
    "paper": PAPER,
    "vibration": VIBRATION,
    "pitt-peters": replace(PAPER, name="pitt-peters", inflow="pitt-peters"),
    "peters-he": replace(PAPER, name="peters-he", inflow="peters-he",
                         inflow_harmonics=VIBRATION.inflow_harmonics,
                         inflow_radial_power=VIBRATION.inflow_radial_power),
    "wake": replace(PAPER, name="wake", wake=True),
    "unsteady": replace(PAPER, name="unsteady", unsteady=True),
    "compressible": replace(PAPER, name="compressible", compressible=True),
    "stations": replace(PAPER, name="stations", exact_quadrature=False),
    # the vibration model with the published 3-state Pitt-Peters inflow instead of the
    # radially converged first-harmonic Peters-He model (same split)
    "vibration-pp": replace(VIBRATION, name="vibration-pp", inflow="pitt-peters"),
    "elastic": replace(PAPER, name="elastic", blade="elastic"),
    "vibration-rigid": replace(VIBRATION, name="vibration-rigid", blade="rigid"),
    "vibration-v1": VIBRATION_V1,
}
#: Sub-models reported beside ``paper`` and ``vibration`` in the vibration table.
SUBMODELS = ("pitt-peters", "peters-he", "wake", "unsteady", "compressible", "elastic")


def model_config(name: str) -> ModelConfig:
    """The named model; ValueError listing the names otherwise."""
    try:
        return MODELS[name]
    except KeyError:
        raise ValueError(f"model: must be one of {', '.join(MODELS)}, got {name!r}") from None


def with_overrides(name: str, inflow: str = "", wake: int = -1, unsteady: int = -1,
                   compressible: int = -1) -> ModelConfig:
    """The named model with some of its switches overridden (the rotor FMU's parameters).

    Parameters
    ----------
    name : str
        A key of :data:`MODELS`.
    inflow : str
        An inflow model of :data:`INFLOW_MODELS`, or "" for the model's own.
    wake, unsteady, compressible : int
        1 on, 0 off, -1 as the model.

    Returns
    -------
    ModelConfig
        Named ``<name>+custom`` (and with the station quadrature) when an override changes it.

    Raises
    ------
    ValueError
        An unknown name or inflow model, or a switch that is not -1, 0 or 1.
    """
    base = model_config(name)
    cfg = replace(base, inflow=inflow) if inflow else base  # validated by ModelConfig
    for key, v in (("wake", wake), ("unsteady", unsteady), ("compressible", compressible)):
        if v not in (-1, 0, 1):
            raise ValueError(f"{key}: must be -1, 0 or 1, got {v!r}")
        if v >= 0:
            cfg = replace(cfg, **{key: bool(v)})
    if cfg != base:
        cfg = replace(cfg, name=f"{name}+custom", exact_quadrature=False)
    return cfg
