"""Where games meet SUMO: the one layer that maps a scenario onto shield games.

* :mod:`.derive`: a scenario and its network geometry to a game's parameters,
  and road users to cells (:class:`~.derive.SumoGame`);
* :mod:`.kinds`: the SUMO game kinds a shield spec can name (:func:`~.kinds.load_any_spec`);
* :mod:`.phantoms`: where road users not seen yet may be;
* :mod:`.cells`: one kind's shield bound to a scenario (:class:`~.cells.KindShield`);
* :mod:`.reference`: the paper's games as SUMO shields;
* :mod:`.world`: a run's world (:class:`~.world.World`: its scenario, network facts,
  conflict geometry and derived games), read once and handed down;
* :mod:`.binding`: a scenario and a spec to one immutable :class:`~.binding.BoundShield`,
  with one explicit :class:`~.binding.ShieldCache` (which makes the worlds).

The game core (:mod:`sumoshield.games`, :mod:`sumoshield.shield`) imports nothing
from here or from :mod:`sumoshield.sim`; the runtime imports from here.
"""
