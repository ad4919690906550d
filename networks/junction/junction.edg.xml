<?xml version="1.0" encoding="UTF-8"?>
<!-- The intersection's edges (one car lane per direction, major road priority
     3 over minor road priority 1) plus a 2 m sidewalk on the right of each edge,
     a separate pedestrian lane (index 0); the car lanes stay passenger only. -->
<edges>
    <edge id="W2C" from="W" to="C" priority="3" numLanes="1" speed="13.89" allow="passenger" sidewalkWidth="2.0"/>
    <edge id="C2E" from="C" to="E" priority="3" numLanes="1" speed="13.89" allow="passenger" sidewalkWidth="2.0"/>
    <edge id="E2C" from="E" to="C" priority="3" numLanes="1" speed="13.89" allow="passenger" sidewalkWidth="2.0"/>
    <edge id="C2W" from="C" to="W" priority="3" numLanes="1" speed="13.89" allow="passenger" sidewalkWidth="2.0"/>
    <edge id="S2C" from="S" to="C" priority="1" numLanes="1" speed="13.89" allow="passenger" sidewalkWidth="2.0"/>
    <edge id="C2N" from="C" to="N" priority="1" numLanes="1" speed="13.89" allow="passenger" sidewalkWidth="2.0"/>
    <edge id="N2C" from="N" to="C" priority="1" numLanes="1" speed="13.89" allow="passenger" sidewalkWidth="2.0"/>
    <edge id="C2S" from="C" to="S" priority="1" numLanes="1" speed="13.89" allow="passenger" sidewalkWidth="2.0"/>
</edges>
