<?xml version="1.0" encoding="UTF-8"?>
<!-- Only straight-through movements: the ego crosses S->N, the major road
     carries W->E and E->W; N->S exists for symmetry. No turns, no U-turns. -->
<connections>
    <connection from="W2C" to="C2E"/>
    <connection from="E2C" to="C2W"/>
    <connection from="S2C" to="C2N"/>
    <connection from="N2C" to="C2S"/>
</connections>
