<?xml version="1.0" encoding="UTF-8"?>
<!-- Straight-through car movements only (as the intersection's), and two zebra
     crossings (pedestrians have priority) at C over the ego's arms: the south
     arm, just before the ego enters C, and the north arm, just after it leaves. -->
<connections>
    <connection from="W2C" to="C2E" fromLane="1" toLane="1"/>
    <connection from="E2C" to="C2W" fromLane="1" toLane="1"/>
    <connection from="S2C" to="C2N" fromLane="1" toLane="1"/>
    <connection from="N2C" to="C2S" fromLane="1" toLane="1"/>
    <crossing node="C" edges="S2C C2S" priority="true" width="4.0"/>
    <crossing node="C" edges="C2N N2C" priority="true" width="4.0"/>
</connections>
