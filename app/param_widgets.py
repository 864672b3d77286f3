"""How a WalkParams field is shown in the side panel: its widget (slider, number box,
dropdown or checkbox), label, hint and step, and when a change of it applies, all drawn
from the field's metadata in walking.params (the single source of truth)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import viser

from walking.params import fields_applying

# --- tabs and folders ---
GROUP_TITLES = {"gait": "Gait", "planner": "CoM planner", "contact": "Contact and friction",
                "weights": "Task weights",
                "gains": "Task gains", "sim": "Simulation model",
                "balance": "Balance: DCM step adjustment"}
GROUPS_EXPANDED = ("gait", "balance", "contact", "weights")  # the others start folded
# --- widgets ---
SLIDER_GROUPS = ("gait", "planner", "contact", "sim")  # other float groups get number boxes
SLIDER_DIVISIONS = 100  # a slider's step is about (hi - lo) / this, rounded down to 10^k
NUMBER_STEP = 0.001
APPLIES_TEXT = {"tick": "next tick", "step": "next step", "reset": "on Reset"}
# Fields shown by the method's own symbols (the README and the Explain tab use them);
# the others by their name with spaces.
METHOD_NAMES = {"t_dsp": "T_DSP", "t_ssp": "T_SSP"}


def display_name(name: str) -> str:
    """How field `name` is called on the page."""
    return METHOD_NAMES.get(name, name.replace("_", " "))


def _names(when: str) -> str:
    return ", ".join(display_name(name) for name in fields_applying(when))


# Generated from walking.params's "applies" metadata.
APPLY_NOTE = (
    "**When changes apply.** At the next 1 ms control tick: " + _names("tick") + ". "
    "From the next step (the remaining footsteps are re-planned at the next double "
    "support): " + _names("step") + ". On Reset (they change the simulated world): "
    + _names("reset") + ". Before the walk starts (t = 0) every change applies at once.")


def applies_when(f: dataclasses.Field) -> str:
    """"tick", "step" or "reset": when a change of field `f` reaches the walk."""
    return str(f.metadata["applies"])


def slider_step(lo: float, hi: float) -> float:
    """10^k just below (hi - lo) / SLIDER_DIVISIONS."""
    return 10.0 ** math.floor(math.log10((hi - lo) / SLIDER_DIVISIONS))


def uses_slider(f: dataclasses.Field) -> bool:
    """Floats of the slider groups get sliders (their range is drawn under them); the
    others get number boxes (weights and gains span decades)."""
    return f.metadata["kind"] == "float" and f.metadata["group"] in SLIDER_GROUPS


def control_label(f: dataclasses.Field) -> str:
    """The field's name with its unit, and its range for number boxes."""
    meta = f.metadata
    unit = meta.get("unit", "")
    label = display_name(f.name) + (f" [{unit}]" if unit else "")
    if meta["kind"] == "float" and not uses_slider(f):
        label += f" ({meta['lo']:g} to {meta['hi']:g})"
    return label


def control_hint(f: dataclasses.Field) -> str:
    meta = f.metadata
    parts = [meta.get("help", "")]
    if meta["kind"] == "float":
        unit = f" {meta['unit']}" if meta.get("unit") else ""
        parts.append(f"range {meta['lo']:g} to {meta['hi']:g}{unit}")
    parts.append(f"applies: {APPLIES_TEXT[applies_when(f)]}")
    return "; ".join(p for p in parts if p)


def applies_summary(fields: list[dataclasses.Field]) -> str:
    """The line at the top of a folder: when its fields' changes apply."""
    whens = {applies_when(f) for f in fields}
    if len(whens) == 1:
        return f"*Changes here apply {APPLIES_TEXT[whens.pop()]}.*"
    parts = [f"{display_name(f.name)}: {APPLIES_TEXT[applies_when(f)]}" for f in fields]
    return "*Changes apply:* " + "; ".join(parts) + "."


def add_param_widget(gui: viser.GuiApi, f: dataclasses.Field, value: Any) -> Any:
    """The widget of field `f`, showing `value`. Float fields get float-typed controls
    (viser would cast an integer control's values with int(), unbounded)."""
    meta = f.metadata
    label, hint = control_label(f), control_hint(f)
    if meta["kind"] == "float":
        lo, hi = float(meta["lo"]), float(meta["hi"])
        if uses_slider(f):
            return gui.add_slider(label, lo, hi, slider_step(lo, hi), float(value), hint=hint)
        step = lo if lo > 0 else NUMBER_STEP
        return gui.add_number(label, float(value), min=lo, max=hi, step=step, hint=hint)
    if meta["kind"] == "choice":
        return gui.add_dropdown(label, list(meta["choices"]), initial_value=value, hint=hint)
    return gui.add_checkbox(label, bool(value), hint=hint)
