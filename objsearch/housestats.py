"""Statistics of a house that a generated corpus should share with real homes (docs/corpus.md).

:func:`house_stats` measures one world with its placements through the project's own readers
(``objsearch.world``, ``objsearch.simulation``), so the same numbers are taken on a real house and
on a generated one; :func:`pooled` adds houses up. What is counted:

* rooms: count, type, floor area [m²] (the room polygons), whether the room is a corridor or hall
  (types ``corridor`` and ``foyer``);
* furniture: mapped objects per class, and per m² of floor;
* targets: the share visible from their room's entrance (``target_visible_any`` with the shipped
  default profile's sensor: within [d_min, d_max], line of sight through ``World.opaque``, turning
  on the spot: the paper's-protocol episodes whose shortest path ℓ is 0), and their supports' classes.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

HALL_TYPES = ("corridor", "foyer")  #: room types counted as corridors or halls


@dataclass
class HouseStats:
    rooms: list[tuple[str, float]] = field(default_factory=list)  # (type, area m²)
    furniture: Counter = field(default_factory=Counter)  # class -> count
    supports: Counter = field(default_factory=Counter)  # support class -> placements
    placements: int = 0
    visible: int = 0
    houses: int = 1

    @property
    def area_m2(self) -> float:
        return sum(a for _, a in self.rooms)

    @property
    def furniture_per_m2(self) -> float:
        return sum(self.furniture.values()) / self.area_m2 if self.area_m2 else float("nan")

    @property
    def visible_share(self) -> float:
        return self.visible / self.placements if self.placements else float("nan")

    def area_by_type(self) -> dict[str, list[float]]:
        out: dict[str, list[float]] = {}
        for t, a in self.rooms:
            out.setdefault(t, []).append(a)
        return out


def house_stats(world, placements, sensor=None) -> HouseStats:
    """The statistics of one ``world`` (objsearch.world.World) with its ``placements`` (Placement list);
    ``sensor``: the sensor model of visibility [default: the shipped default profile's]."""
    from .simulation import target_visible_any
    from .world import polygon_area

    if sensor is None:
        from .profile import load_profile

        sensor = load_profile().config.sensor
    s = HouseStats(rooms=[(r.type, float(polygon_area(r.polygon))) for r in world.rooms],
                   furniture=Counter(o.cls for o in world.objects))
    classes = {o.id: o.cls for o in world.objects}
    for p in placements:
        s.placements += 1
        s.supports[classes.get(p.support, str(p.support))] += 1
        room = world.room_at(p.x, p.y)
        if room is not None and room.entrance is not None:
            ex, ey = room.entrance
            s.visible += bool(target_visible_any(world, sensor, ex, ey, p, world.opaque))
    return s


def pooled(stats) -> HouseStats:
    """Houses added up: rooms listed together, counts summed."""
    out = HouseStats(houses=0)
    for s in stats:
        out.rooms += s.rooms
        out.furniture += s.furniture
        out.supports += s.supports
        out.placements += s.placements
        out.visible += s.visible
        out.houses += s.houses
    return out
