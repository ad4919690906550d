<?xml version="1.0" encoding="UTF-8"?>
<!-- One lane per direction. The major road (priority 3) has right of way over
     the minor road (priority 1); cars only, no sidewalks. -->
<edges>
    <edge id="W2C" from="W" to="C" priority="3" numLanes="1" speed="13.89" allow="passenger"/>
    <edge id="C2E" from="C" to="E" priority="3" numLanes="1" speed="13.89" allow="passenger"/>
    <edge id="E2C" from="E" to="C" priority="3" numLanes="1" speed="13.89" allow="passenger"/>
    <edge id="C2W" from="C" to="W" priority="3" numLanes="1" speed="13.89" allow="passenger"/>
    <edge id="S2C" from="S" to="C" priority="1" numLanes="1" speed="13.89" allow="passenger"/>
    <edge id="C2N" from="C" to="N" priority="1" numLanes="1" speed="13.89" allow="passenger"/>
    <edge id="N2C" from="N" to="C" priority="1" numLanes="1" speed="13.89" allow="passenger"/>
    <edge id="C2S" from="C" to="S" priority="1" numLanes="1" speed="13.89" allow="passenger"/>
</edges>
