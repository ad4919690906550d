<?xml version="1.0" encoding="UTF-8"?>
<!-- One car lane each way plus a 2 m sidewalk on the right of each edge:
     eastbound edges carry the south sidewalk, westbound ones the north one. -->
<edges>
    <edge id="W2X" from="W" to="X" priority="1" numLanes="1" speed="13.89" sidewalkWidth="2.0"/>
    <edge id="X2E" from="X" to="E" priority="1" numLanes="1" speed="13.89" sidewalkWidth="2.0"/>
    <edge id="E2X" from="E" to="X" priority="1" numLanes="1" speed="13.89" sidewalkWidth="2.0"/>
    <edge id="X2W" from="X" to="W" priority="1" numLanes="1" speed="13.89" sidewalkWidth="2.0"/>
</edges>
