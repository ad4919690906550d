<?xml version="1.0" encoding="UTF-8"?>
<!-- Straight-through movements only, and one zebra crossing (pedestrians have
     priority) over the east arm of X, i.e. just after the ego passes X. -->
<connections>
    <connection from="W2X" to="X2E" fromLane="1" toLane="1"/>
    <connection from="E2X" to="X2W" fromLane="1" toLane="1"/>
    <crossing node="X" edges="X2E E2X" priority="true" width="4.0"/>
</connections>
