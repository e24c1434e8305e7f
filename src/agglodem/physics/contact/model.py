"""A contact model: one normal law, one tangential law, one damping law, and their options.

`ContactModel` is what a user chooses (by slot, or a named set with
`ContactModel.named(NAME)`); it is checked once, at set-up, and handed to the
kernels as the integers of `ContactFlags`. The composition itself, the same for
every contact, pair or wall, is in compose.py. The laws and every option are
described in docs/model.md; the `lammps-jkr` set in docs/lammps-jkr.md.

Every option defaults to the paper's reading; every result file records the model.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import NamedTuple

from ...config import check_known_keys
from ...errors import InputError
from ...settings.schema import validate
from . import slots

#: Name -> (code, one line for errors and docs), per slot.
NORMAL_LAWS = {
    "jkr": (slots.NORMAL_JKR, "JKR after Thornton & Yin with hysteresis (Hertz where gamma = 0)"),
    "hertz": (slots.NORMAL_HERTZ, "Hertz, no adhesion"),
}
TANGENTIAL_LAWS = {
    "thornton-yin": (slots.TANGENTIAL_THORNTON_YIN, "Savkoor-Briggs peeling, then Mindlin-Deresiewicz"),
    "mindlin-deresiewicz": (slots.TANGENTIAL_MINDLIN_DERESIEWICZ, "Mindlin-Deresiewicz from first touch"),
    "linear-mindlin": (slots.TANGENTIAL_LINEAR, "LAMMPS 'tangential mindlin': linear spring 8 G* a, Coulomb cap"),
}
DAMPING_LAWS = {
    "restitution": (slots.DAMPING_RESTITUTION, "2 beta sqrt(m* k), beta from the restitution (paper Eqs. 9-10)"),
    "tsuji": (slots.DAMPING_TSUJI, "LAMMPS 'damping tsuji': alpha(e) sqrt(m* k)"),
}
_OPTION_CODES = {
    "pull_off_radius": {"effective": slots.PULL_OFF_EFFECTIVE, "particle": slots.PULL_OFF_PARTICLE},
    "bond_break": {"tear_off": slots.BREAK_TEAR_OFF, "max_tension": slots.BREAK_MAX_TENSION},
    "normal_damping_stiffness": {"jkr": slots.DAMPING_STIFFNESS_JKR, "hertz": slots.DAMPING_STIFFNESS_HERTZ},
    "torque_arm": {"contact": slots.TORQUE_ARM_CONTACT, "radius": slots.TORQUE_ARM_RADIUS,
                   "lammps": slots.TORQUE_ARM_LAMMPS},
}


@dataclass(frozen=True, kw_only=True)
class ContactOptions:
    """Choices the paper leaves open (docs/model.md, "Options"); defaults follow the paper.

    pull_off_radius : "effective" (P_c = 3 pi gamma R*) or "particle" (R_i); normal law jkr.
    bond_break : "tear_off" (-alpha_F) or "max_tension" (-0.48075 alpha_F, LAMMPS); normal law jkr.
    slide_during_peeling : apply the sliding limit during peeling too (default False);
      tangential law thornton-yin.
    continuous_sliding_limit : T_s = min(Eq. 7, Eq. 8) (default False: switch at -0.3 P_c);
      tangential laws thornton-yin and mindlin-deresiewicz.
    normal_damping_stiffness : "jkr" (dP/dalpha) or "hertz" (2 E* a); damping law restitution.
    torque_arm : "contact" (R - alpha/2), "radius" (R), or "lammps" (R in the contact velocity,
      R - alpha/2 in pair torques, R in wall torques, as LAMMPS 2021's granular package).
    """

    pull_off_radius: str = "effective"
    bond_break: str = "tear_off"
    slide_during_peeling: bool = False
    continuous_sliding_limit: bool = False
    normal_damping_stiffness: str = "jkr"
    torque_arm: str = "contact"

    def __post_init__(self):
        validate(self)  # each option's choices: agglodem.settings (docs/options.md), from _OPTION_CODES

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "ContactOptions":
        check_known_keys(cls, d, "contact options")
        return cls(**d)

    def code(self, name) -> int:
        """The kernels' integer for option `name`."""
        return _OPTION_CODES[name][getattr(self, name)]


class ContactFlags(NamedTuple):
    """A `ContactModel` as plain ints, bools and floats for the numba kernels (codes in slots.py)."""

    normal: int
    tangential: int
    damping: int
    pull_off_radius: int
    bond_break: int
    slide_during_peeling: bool
    continuous_sliding_limit: bool
    normal_damping_stiffness: int
    torque_arm: int


@dataclass(frozen=True, kw_only=True)
class ContactModel:
    """One contact model: a law in each slot, and the options (docs/model.md).

    normal : "jkr" (default) or "hertz".
    tangential : "thornton-yin" (default), "mindlin-deresiewicz" or "linear-mindlin".
    damping : "restitution" (default) or "tsuji".
    options : `ContactOptions` (each option belongs to a slot's law; set on another law, refused).
    tangential_damping_ratio : LAMMPS's x_gamma,t of "linear-mindlin" (tangential over normal
      dashpot coefficient) [-]; None: sqrt(4 G*/E*), which makes the dashpots of the linear
      spring and of the default model alike in the Hertz limit (docs/lammps-jkr.md).
    name : the named set it came from ("custom" when built slot by slot).

    A combination that has no meaning is refused here, with what to change.
    """

    normal: str = "jkr"
    tangential: str = "thornton-yin"
    damping: str = "restitution"
    options: ContactOptions = field(default_factory=ContactOptions)
    tangential_damping_ratio: float | None = None
    name: str = "custom"

    def __post_init__(self):
        validate(self)  # slots from the law tables, tangential_damping_ratio: agglodem.settings
        if not isinstance(self.options, ContactOptions):
            raise InputError("options must be an agglodem ContactOptions")
        self._refuse_bad_combinations()

    def _refuse_bad_combinations(self):
        o, default = self.options, ContactOptions()
        if self.tangential == "thornton-yin" and self.normal != "jkr":
            raise InputError(f"tangential law 'thornton-yin' peels adhesive bonds and needs the normal law 'jkr' "
                             f"(got normal {self.normal!r}): use tangential 'mindlin-deresiewicz' with a "
                             f"non-adhesive normal law")
        if self.normal != "jkr":
            for name in ("pull_off_radius", "bond_break"):
                if getattr(o, name) != getattr(default, name):
                    raise InputError(f"option {name} = {getattr(o, name)!r} belongs to the normal law 'jkr' "
                                     f"(got normal {self.normal!r}): drop it or use normal 'jkr'")
        if o.slide_during_peeling and self.tangential != "thornton-yin":
            raise InputError(f"option slide_during_peeling belongs to the tangential law 'thornton-yin' (the only "
                             f"one that peels), got tangential {self.tangential!r}: drop it")
        if o.continuous_sliding_limit and self.tangential == "linear-mindlin":
            raise InputError("option continuous_sliding_limit belongs to the paper's sliding criteria (tangential "
                             "'thornton-yin' or 'mindlin-deresiewicz'); 'linear-mindlin' caps at mu |P + 2 P_c|: "
                             "drop it")
        if o.normal_damping_stiffness != default.normal_damping_stiffness and self.damping != "restitution":
            raise InputError(f"option normal_damping_stiffness belongs to the damping law 'restitution' "
                             f"(got damping {self.damping!r}, which has its own stiffness): drop it")
        if (self.damping == "tsuji") != (self.tangential == "linear-mindlin"):
            raise InputError("damping 'tsuji' and tangential 'linear-mindlin' come together (LAMMPS composes its "
                             "Tsuji dashpot with its linear spring, the tangential dashpot a fraction of the "
                             f"normal one); got tangential {self.tangential!r} with damping {self.damping!r}: use "
                             "both, or neither")
        if self.tangential_damping_ratio is not None and self.tangential != "linear-mindlin":
            raise InputError("tangential_damping_ratio belongs to the tangential law 'linear-mindlin': drop it")

    @classmethod
    def named(cls, name: str) -> "ContactModel":
        """A named model set: "thornton-yin" (the paper's, default), "lammps-jkr", "hertz-mindlin"."""
        if name not in NAMED_MODELS:
            raise InputError(f"unknown contact model {name!r}: choose one of {list(NAMED_MODELS)} "
                             f"(docs/model.md), or give the slots")
        return replace(NAMED_MODELS[name], name=name)

    @property
    def adhesive(self) -> bool:
        """Whether the normal law can carry adhesion (gamma > 0 allowed)."""
        return self.normal == "jkr"

    def to_dict(self) -> dict:
        d = asdict(self)
        d["options"] = self.options.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ContactModel":
        check_known_keys(cls, d, "contact model")
        d = dict(d)
        if "options" in d:
            d["options"] = ContactOptions.from_dict(d["options"])
        return cls(**d)

    def flags(self) -> ContactFlags:
        """The integer form the kernels take."""
        o = self.options
        return ContactFlags(
            normal=NORMAL_LAWS[self.normal][0], tangential=TANGENTIAL_LAWS[self.tangential][0],
            damping=DAMPING_LAWS[self.damping][0], pull_off_radius=o.code("pull_off_radius"),
            bond_break=o.code("bond_break"), slide_during_peeling=bool(o.slide_during_peeling),
            continuous_sliding_limit=bool(o.continuous_sliding_limit),
            normal_damping_stiffness=o.code("normal_damping_stiffness"), torque_arm=o.code("torque_arm"))


NAMED_MODELS = {
    # the paper's model (Nguyen, Curtis & Salari 2024; Thornton & Yin 1991)
    "thornton-yin": ContactModel(),
    # LAMMPS pair_style granular jkr + tangential mindlin + damping tsuji, fix wall/gran hertz/material
    "lammps-jkr": ContactModel(tangential="linear-mindlin", damping="tsuji",
                               options=ContactOptions(bond_break="max_tension", torque_arm="lammps")),
    # a non-adhesive reference: Hertz with Mindlin-Deresiewicz friction and the paper's dashpot
    "hertz-mindlin": ContactModel(normal="hertz", tangential="mindlin-deresiewicz"),
}


def as_model(model=None, options=None) -> ContactModel:
    """The `ContactModel` a caller meant: a model, or the default slots with `options`, or the default."""
    if model is not None and options is not None:
        raise InputError("give a contact model or contact options, not both (a model holds its options)")
    if model is not None:
        if isinstance(model, str):
            return ContactModel.named(model)
        if not isinstance(model, ContactModel):
            raise InputError("model must be an agglodem ContactModel or the name of one")
        return model
    if options is None:
        return ContactModel.named("thornton-yin")
    if not isinstance(options, ContactOptions):
        raise InputError("options must be an agglodem ContactOptions")
    return replace(ContactModel.named("thornton-yin"), options=options)


__all__ = ["ContactModel", "ContactOptions", "ContactFlags", "NAMED_MODELS", "as_model",
           "NORMAL_LAWS", "TANGENTIAL_LAWS", "DAMPING_LAWS"]
