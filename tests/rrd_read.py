"""Reading a Rerun recording back in tests, with no package beyond rerun-sdk: its default
blueprint (views, panels, cameras) and its static and temporal components."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from rerun.chunk import RrdReader

# rerun.blueprint.components.PanelState as stored
PANEL_STATES = {1: "hidden", 2: "collapsed", 3: "expanded"}


def _union(arr, i: int):
    """(kind, value) of element i of a dense-union array (TimeRangeBoundary: Infinite, Absolute, ...)."""
    kind = arr.type.field(arr.type_codes[i].as_py()).name
    return kind, arr[i].as_py()


def _value(col, name: str):
    """A blueprint component's value: the time range of a TimeAxis as ((kind, start), (kind, end)),
    VisibleTimeRanges as a list of {timeline, range}, anything else as its Python value unwrapped
    from one-element lists."""
    if name.endswith(":view_range"):
        rng = col.flatten()
        return _union(rng.field("start"), 0), _union(rng.field("end"), 0)
    v = col.to_pylist()[0]
    if name.endswith(":ranges"):
        return v
    while isinstance(v, list) and len(v) == 1:
        v = v[0]
    return v


@dataclass
class View:
    """One view of a blueprint: its class ("3D", "TimeSeries", "TextLog"), origin, name and
    properties by archetype ("EyeControls3D" -> {"position": ...})."""

    kind: str
    origin: str
    name: str
    properties: dict[str, dict] = field(default_factory=dict)


def blueprint(path) -> tuple[dict[str, View], dict]:
    """The default blueprint of the recording at `path`: its views by name, and the panels
    ({"time_panel": {"state": "expanded", "timeline": ...}, "blueprint_panel": ..., ...})."""
    reader = RrdReader(str(path))
    (store,) = reader.blueprints()
    entities: dict[str, dict] = {}
    for ch in reader.stream(store=store):
        b = ch.to_record_batch()
        comps = entities.setdefault(str(ch.entity_path), {})
        for name in b.schema.names:
            if ":" in name:
                comps[name] = _value(b.column(name), name)
    views = {}
    for path, comps in entities.items():
        if path.startswith("/view/") and path.count("/") == 2:
            props = {}
            for sub, c in entities.items():
                if sub.startswith(path + "/"):
                    props[sub.rsplit("/", 1)[1]] = {k.split(":", 1)[1]: v for k, v in c.items()}
            v = View(comps["ViewBlueprint:class_identifier"], comps["ViewBlueprint:space_origin"],
                     comps["ViewBlueprint:display_name"], props)
            views[v.name] = v
    panels = {}
    for p in ("time_panel", "blueprint_panel", "selection_panel"):
        c = {k.split(":", 1)[1]: v for k, v in entities.get(f"/{p}", {}).items()}
        if "state" in c:
            c["state"] = PANEL_STATES[c["state"]]
        panels[p] = c
    return views, panels


def static(path, entity: str, component: str):
    """The static value of `component` (e.g. "LineStrips3D:strips") of `entity`, as Python lists."""
    for ch in RrdReader(str(path)).stream().filter(content=entity, is_static=True, components=component):
        return ch.to_record_batch().column(component).to_pylist()[0]
    raise KeyError(f"{path}: no static {component} at {entity}")


def scalars(path, entity: str, timeline: str) -> tuple[np.ndarray, np.ndarray]:
    """(timeline values, scalars) of a Scalars entity, concatenated over its chunks and sorted;
    a duration timeline in s, a sequence as integers."""
    ts, vs = [], []
    for ch in RrdReader(str(path)).stream().filter(content=entity, is_static=False, components="Scalars:scalars"):
        b = ch.to_record_batch()
        t = b.column(timeline).to_numpy().astype("int64")
        ts.append(t / 1e9 if "duration" in str(b.schema.field(timeline).type) else t)
        vs.append(np.concatenate([np.asarray(x, float) for x in b.column("Scalars:scalars").to_pylist()]))
    t, v = np.concatenate(ts), np.concatenate(vs)
    o = np.argsort(t, kind="stable")
    return t[o], v[o]


WHOLE = (("Infinite", None), ("Infinite", None))   # a view range open at both ends


def assert_opens_on_the_whole_energy_range(series: list, panels: dict) -> None:
    """plan.rrd's time series views show their whole `energy_m` timeline, with the time panel
    expanded on it and the side panels collapsed."""
    for v in series:
        assert v.properties["TimeAxis"]["view_range"] == WHOLE, v.name
        assert v.properties["VisibleTimeRanges"]["ranges"] == [{"timeline": "energy_m",
                                                                "range": {"start": None, "end": None}}]
    assert panels["time_panel"]["state"] == "expanded" and panels["time_panel"]["timeline"] == "energy_m"
    assert panels["blueprint_panel"]["state"] == "collapsed" and panels["selection_panel"]["state"] == "collapsed"
