<?xml version="1.0" encoding="UTF-8"?>

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="-250.00,0.00,250.00,0.00" origBoundary="-250.00,0.00,250.00,0.00" projParameter="!"/>

    <edge id=":E_w0" function="walkingarea">
        <lane id=":E_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.40" width="2.00" shape="250.00,3.20 250.00,5.20 250.00,-5.20 250.00,-3.20"/>
    </edge>
    <edge id=":W_w0" function="walkingarea">
        <lane id=":W_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.40" width="2.00" shape="-250.00,-3.20 -250.00,-5.20 -250.00,5.20 -250.00,3.20"/>
    </edge>
    <edge id=":X_0" function="internal">
        <lane id=":X_0_0" index="0" disallow="pedestrian" speed="13.89" length="4.00" shape="2.00,1.60 -2.00,1.60"/>
    </edge>
    <edge id=":X_1" function="internal">
        <lane id=":X_1_0" index="0" disallow="pedestrian" speed="13.89" length="4.00" shape="-2.00,-1.60 2.00,-1.60"/>
    </edge>
    <edge id=":X_c0" function="crossing" crossingEdges="X2E E2X">
        <lane id=":X_c0_0" index="0" allow="pedestrian" speed="2.78" length="6.40" width="4.00" shape="0.00,-3.20 0.00,3.20" outlineShape="2.00,-3.20 2.00,3.20 -2.00,4.20 -2.00,5.20 2.00,5.20 2.00,3.20 -2.00,3.20 -2.00,-3.20"/>
    </edge>
    <edge id=":X_w0" function="walkingarea">
        <lane id=":X_w0_0" index="0" allow="pedestrian" speed="2.78" length="2.82" width="4.00" shape="-2.00,3.20 -2.00,5.20 2.00,5.20 2.00,3.20 -2.00,3.20"/>
    </edge>
    <edge id=":X_w1" function="walkingarea">
        <lane id=":X_w1_0" index="0" allow="pedestrian" speed="2.78" length="2.82" width="4.00" shape="-2.00,-3.20 2.00,-3.20 2.00,-5.20 -2.00,-5.20 -2.00,-3.20"/>
    </edge>

    <edge id="E2X" from="E" to="X" priority="1">
        <lane id="E2X_0" index="0" allow="pedestrian" speed="13.89" length="248.00" width="2.00" shape="250.00,4.20 2.00,4.20"/>
        <lane id="E2X_1" index="1" disallow="pedestrian" speed="13.89" length="248.00" shape="250.00,1.60 2.00,1.60"/>
    </edge>
    <edge id="W2X" from="W" to="X" priority="1">
        <lane id="W2X_0" index="0" allow="pedestrian" speed="13.89" length="248.00" width="2.00" shape="-250.00,-4.20 -2.00,-4.20"/>
        <lane id="W2X_1" index="1" disallow="pedestrian" speed="13.89" length="248.00" shape="-250.00,-1.60 -2.00,-1.60"/>
    </edge>
    <edge id="X2E" from="X" to="E" priority="1">
        <lane id="X2E_0" index="0" allow="pedestrian" speed="13.89" length="248.00" width="2.00" shape="2.00,-4.20 250.00,-4.20"/>
        <lane id="X2E_1" index="1" disallow="pedestrian" speed="13.89" length="248.00" shape="2.00,-1.60 250.00,-1.60"/>
    </edge>
    <edge id="X2W" from="X" to="W" priority="1">
        <lane id="X2W_0" index="0" allow="pedestrian" speed="13.89" length="248.00" width="2.00" shape="-2.00,4.20 -250.00,4.20"/>
        <lane id="X2W_1" index="1" disallow="pedestrian" speed="13.89" length="248.00" shape="-2.00,1.60 -250.00,1.60"/>
    </edge>

    <junction id="E" type="dead_end" x="250.00" y="0.00" incLanes="X2E_0 X2E_1" intLanes="" shape="250.00,0.00 250.00,-5.20 250.00,0.00"/>
    <junction id="W" type="dead_end" x="-250.00" y="0.00" incLanes="X2W_0 X2W_1" intLanes="" shape="-250.00,0.00 -250.00,5.20 -250.00,0.00"/>
    <junction id="X" type="priority" x="0.00" y="0.00" incLanes="E2X_0 E2X_1 W2X_0 W2X_1 :X_w1_0" intLanes=":X_0_0 :X_1_0 :X_c0_0" shape="2.00,5.20 2.00,-5.20 -2.00,-5.20 -2.00,5.20">
        <request index="0" response="100" foes="100" cont="0"/>
        <request index="1" response="100" foes="100" cont="0"/>
        <request index="2" response="000" foes="011" cont="0"/>
    </junction>

    <connection from="E2X" to="X2W" fromLane="1" toLane="1" via=":X_0_0" dir="s" state="m"/>
    <connection from="W2X" to="X2E" fromLane="1" toLane="1" via=":X_1_0" dir="s" state="m"/>

    <connection from=":X_0" to="X2W" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":X_1" to="X2E" fromLane="0" toLane="1" dir="s" state="M"/>

    <connection from=":E_w0" to="E2X" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="X2E" to=":E_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":W_w0" to="W2X" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="X2W" to=":W_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":X_c0" to=":X_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":X_w0" to="X2W" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="E2X" to=":X_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":X_w1" to=":X_c0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":X_w1" to="X2E" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="W2X" to=":X_w1" fromLane="0" toLane="0" dir="s" state="M"/>
</net>
