"""The headline numbers of a particle set (:meth:`ParticleSet.summary`)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Summary"]


@dataclass(frozen=True)
class Summary:
    """Headline numbers of a particle set; ``str()`` reads as text, ``as_dict()`` as JSON."""

    n: int
    lattice: str
    spacing: float
    domain: str
    domain_volume: float | None
    density: float | None
    mass_rule: str
    nominal_mass: float | None
    consistent_mass: float | None
    relative_mass_difference: float | None
    total_mass: float
    h_min: float
    h_max: float
    kernel: str
    kernel_support: float
    support_radius: float | None
    net_neighbours_inclusive: int | None
    net_neighbours_strict: int | None
    net_note: str = ""
    neighbour_note: str = ""
    bodies: tuple[tuple[str, int, int, str, float], ...] = ()
    dim: int = 3

    def as_dict(self) -> dict:
        """Return the summary as plain Python types."""
        data = dict(self.__dict__)
        data["bodies"] = [{"name": b, "type": t, "count": c, "mass_rule": r, "total_mass": m}
                          for b, t, c, r, m in self.bodies]
        return data

    def __str__(self) -> str:
        def num(value, fmt=".6g"):
            return "n/a" if value is None else format(value, fmt)

        h = num(self.h_min) if self.h_min == self.h_max else f"{self.h_min:.6g} .. {self.h_max:.6g}"
        lines = [
            f"particles            {self.n}",
            f"net                  {self.lattice}, spacing {self.spacing:.6g}",
        ]
        if self.net_note:
            lines.append(f"                     {self.net_note}")
        lines += [
            f"domain               {self.domain}, "
            f"{'area' if self.dim == 2 else 'volume'} {num(self.domain_volume)}",
            f"density              {num(self.density)}",
            f"nominal mass         {num(self.nominal_mass)}  (rho * V_p)",
            f"consistent mass      {num(self.consistent_mass)}  (rho * V / n)",
            f"relative difference  {num(self.relative_mass_difference, '.3e')}  "
            "(consistent / nominal - 1)",
            f"mass used            {self.mass_rule}, total {self.total_mass:.6g}"
            + ("  (two-dimensional: masses per unit thickness)" if self.dim == 2 else ""),
            f"smoothing length h   {h}",
        ]
        if self.support_radius is not None:
            lines.append(
                f"net neighbours       {num(self.net_neighbours_inclusive, 'd')} within "
                f"{self.kernel_support:g}h = {self.support_radius:.6g} ({self.kernel}) inclusive, "
                f"{num(self.net_neighbours_strict, 'd')} strictly inside"
            )
        if self.neighbour_note:
            lines.append(f"                     {self.neighbour_note}")
        if len(self.bodies) > 1:
            lines.append("bodies               name, type, particles, mass rule, total mass")
            lines += [f"                     {name}, {t}, {count}, {rule}, {total:.6g}"
                      for name, t, count, rule, total in self.bodies]
        return "\n".join(lines)
