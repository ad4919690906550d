<?xml version="1.0" encoding="UTF-8"?>

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="-250.00,-250.00,250.00,250.00" origBoundary="-250.00,-250.00,250.00,250.00" projParameter="!"/>

    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" allow="passenger" speed="13.89" length="14.40" shape="-1.60,7.20 -1.60,-7.20"/>
    </edge>
    <edge id=":C_1" function="internal">
        <lane id=":C_1_0" index="0" allow="passenger" speed="13.89" length="14.40" shape="7.20,1.60 -7.20,1.60"/>
    </edge>
    <edge id=":C_2" function="internal">
        <lane id=":C_2_0" index="0" allow="passenger" speed="13.89" length="14.40" shape="1.60,-7.20 1.60,7.20"/>
    </edge>
    <edge id=":C_3" function="internal">
        <lane id=":C_3_0" index="0" allow="passenger" speed="13.89" length="14.40" shape="-7.20,-1.60 7.20,-1.60"/>
    </edge>
    <edge id=":C_c0" function="crossing" crossingEdges="C2N N2C">
        <lane id=":C_c0_0" index="0" allow="pedestrian" speed="2.78" length="6.40" width="4.00" shape="3.20,5.20 -3.20,5.20" outlineShape="3.20,7.20 -3.20,7.20 -7.20,3.20 -7.20,5.20 -5.20,7.20 -3.20,7.20 -7.20,3.20 7.20,3.20 5.98,3.31 4.98,3.64 4.20,4.20 3.64,4.98 3.31,5.98"/>
    </edge>
    <edge id=":C_c1" function="crossing" crossingEdges="C2S S2C">
        <lane id=":C_c1_0" index="0" allow="pedestrian" speed="2.78" length="6.40" width="4.00" shape="-3.20,-5.20 3.20,-5.20" outlineShape="-3.20,-7.20 3.20,-7.20 7.20,-3.20 7.20,-5.20 5.20,-7.20 3.20,-7.20 7.20,-3.20 -7.20,-3.20 -5.98,-3.31 -4.98,-3.64 -4.20,-4.20 -3.64,-4.98 -3.31,-5.98"/>
    </edge>
    <edge id=":C_w0" function="walkingarea">
        <lane id=":C_w0_0" index="0" allow="pedestrian" speed="2.78" length="3.53" width="4.00" shape="-7.20,3.20 -7.20,5.20 -5.20,7.20 -3.20,7.20 -3.31,5.98 -3.64,4.98 -4.20,4.20 -4.98,3.64 -5.98,3.31"/>
    </edge>
    <edge id=":C_w1" function="walkingarea">
        <lane id=":C_w1_0" index="0" allow="pedestrian" speed="2.78" length="3.53" width="4.00" shape="3.20,7.20 5.20,7.20 7.20,5.20 7.20,3.20 5.98,3.31 4.98,3.64 4.20,4.20 3.64,4.98 3.31,5.98"/>
    </edge>
    <edge id=":C_w2" function="walkingarea">
        <lane id=":C_w2_0" index="0" allow="pedestrian" speed="2.78" length="3.53" width="4.00" shape="7.20,-3.20 7.20,-5.20 5.20,-7.20 3.20,-7.20 3.31,-5.98 3.64,-4.98 4.20,-4.20 4.98,-3.64 5.98,-3.31"/>
    </edge>
    <edge id=":C_w3" function="walkingarea">
        <lane id=":C_w3_0" index="0" allow="pedestrian" speed="2.78" length="3.53" width="4.00" shape="-3.20,-7.20 -5.20,-7.20 -7.20,-5.20 -7.20,-3.20 -5.98,-3.31 -4.98,-3.64 -4.20,-4.20 -3.64,-4.98 -3.31,-5.98"/>
    </edge>
    <edge id=":E_w0" function="walkingarea">
        <lane id=":E_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.40" width="2.00" shape="250.00,3.20 250.00,5.20 250.00,-5.20 250.00,-3.20"/>
    </edge>
    <edge id=":N_w0" function="walkingarea">
        <lane id=":N_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.40" width="2.00" shape="-3.20,250.00 -5.20,250.00 5.20,250.00 3.20,250.00"/>
    </edge>
    <edge id=":S_w0" function="walkingarea">
        <lane id=":S_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.40" width="2.00" shape="3.20,-250.00 5.20,-250.00 -5.20,-250.00 -3.20,-250.00"/>
    </edge>
    <edge id=":W_w0" function="walkingarea">
        <lane id=":W_w0_0" index="0" allow="pedestrian" speed="2.78" length="8.40" width="2.00" shape="-250.00,-3.20 -250.00,-5.20 -250.00,5.20 -250.00,3.20"/>
    </edge>

    <edge id="C2E" from="C" to="E" priority="3">
        <lane id="C2E_0" index="0" allow="pedestrian" speed="13.89" length="242.80" width="2.00" shape="7.20,-4.20 250.00,-4.20"/>
        <lane id="C2E_1" index="1" allow="passenger" speed="13.89" length="242.80" shape="7.20,-1.60 250.00,-1.60"/>
    </edge>
    <edge id="C2N" from="C" to="N" priority="1">
        <lane id="C2N_0" index="0" allow="pedestrian" speed="13.89" length="242.80" width="2.00" shape="4.20,7.20 4.20,250.00"/>
        <lane id="C2N_1" index="1" allow="passenger" speed="13.89" length="242.80" shape="1.60,7.20 1.60,250.00"/>
    </edge>
    <edge id="C2S" from="C" to="S" priority="1">
        <lane id="C2S_0" index="0" allow="pedestrian" speed="13.89" length="242.80" width="2.00" shape="-4.20,-7.20 -4.20,-250.00"/>
        <lane id="C2S_1" index="1" allow="passenger" speed="13.89" length="242.80" shape="-1.60,-7.20 -1.60,-250.00"/>
    </edge>
    <edge id="C2W" from="C" to="W" priority="3">
        <lane id="C2W_0" index="0" allow="pedestrian" speed="13.89" length="242.80" width="2.00" shape="-7.20,4.20 -250.00,4.20"/>
        <lane id="C2W_1" index="1" allow="passenger" speed="13.89" length="242.80" shape="-7.20,1.60 -250.00,1.60"/>
    </edge>
    <edge id="E2C" from="E" to="C" priority="3">
        <lane id="E2C_0" index="0" allow="pedestrian" speed="13.89" length="242.80" width="2.00" shape="250.00,4.20 7.20,4.20"/>
        <lane id="E2C_1" index="1" allow="passenger" speed="13.89" length="242.80" shape="250.00,1.60 7.20,1.60"/>
    </edge>
    <edge id="N2C" from="N" to="C" priority="1">
        <lane id="N2C_0" index="0" allow="pedestrian" speed="13.89" length="242.80" width="2.00" shape="-4.20,250.00 -4.20,7.20"/>
        <lane id="N2C_1" index="1" allow="passenger" speed="13.89" length="242.80" shape="-1.60,250.00 -1.60,7.20"/>
    </edge>
    <edge id="S2C" from="S" to="C" priority="1">
        <lane id="S2C_0" index="0" allow="pedestrian" speed="13.89" length="242.80" width="2.00" shape="4.20,-250.00 4.20,-7.20"/>
        <lane id="S2C_1" index="1" allow="passenger" speed="13.89" length="242.80" shape="1.60,-250.00 1.60,-7.20"/>
    </edge>
    <edge id="W2C" from="W" to="C" priority="3">
        <lane id="W2C_0" index="0" allow="pedestrian" speed="13.89" length="242.80" width="2.00" shape="-250.00,-4.20 -7.20,-4.20"/>
        <lane id="W2C_1" index="1" allow="passenger" speed="13.89" length="242.80" shape="-250.00,-1.60 -7.20,-1.60"/>
    </edge>

    <junction id="C" type="priority" x="0.00" y="0.00" incLanes="N2C_0 N2C_1 E2C_0 E2C_1 S2C_0 S2C_1 W2C_0 W2C_1 :C_w1_0 :C_w3_0" intLanes=":C_0_0 :C_1_0 :C_2_0 :C_3_0 :C_c0_0 :C_c1_0" shape="-5.20,7.20 5.20,7.20 5.42,6.09 5.70,5.70 6.09,5.42 6.59,5.26 7.20,5.20 7.20,-5.20 6.09,-5.42 5.70,-5.70 5.42,-6.09 5.26,-6.59 5.20,-7.20 -5.20,-7.20 -5.42,-6.09 -5.70,-5.70 -6.09,-5.42 -6.59,-5.26 -7.20,-5.20 -7.20,5.20 -6.09,5.42 -5.70,5.70 -5.42,6.09 -5.26,6.59">
        <request index="0" response="111010" foes="111010" cont="0"/>
        <request index="1" response="000000" foes="000101" cont="0"/>
        <request index="2" response="111010" foes="111010" cont="0"/>
        <request index="3" response="000000" foes="000101" cont="0"/>
        <request index="4" response="000000" foes="000101" cont="0"/>
        <request index="5" response="000000" foes="000101" cont="0"/>
    </junction>
    <junction id="E" type="dead_end" x="250.00" y="0.00" incLanes="C2E_0 C2E_1" intLanes="" shape="250.00,0.00 250.00,-5.20 250.00,0.00"/>
    <junction id="N" type="dead_end" x="0.00" y="250.00" incLanes="C2N_0 C2N_1" intLanes="" shape="0.00,250.00 5.20,250.00 0.00,250.00"/>
    <junction id="S" type="dead_end" x="0.00" y="-250.00" incLanes="C2S_0 C2S_1" intLanes="" shape="0.00,-250.00 -5.20,-250.00 0.00,-250.00"/>
    <junction id="W" type="dead_end" x="-250.00" y="0.00" incLanes="C2W_0 C2W_1" intLanes="" shape="-250.00,0.00 -250.00,5.20 -250.00,0.00"/>

    <connection from="E2C" to="C2W" fromLane="1" toLane="1" via=":C_1_0" dir="s" state="M"/>
    <connection from="N2C" to="C2S" fromLane="1" toLane="1" via=":C_0_0" dir="s" state="m"/>
    <connection from="S2C" to="C2N" fromLane="1" toLane="1" via=":C_2_0" dir="s" state="m"/>
    <connection from="W2C" to="C2E" fromLane="1" toLane="1" via=":C_3_0" dir="s" state="M"/>

    <connection from=":C_0" to="C2S" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":C_1" to="C2W" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":C_2" to="C2N" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":C_3" to="C2E" fromLane="0" toLane="1" dir="s" state="M"/>

    <connection from=":C_c0" to=":C_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_c1" to=":C_w2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w0" to="C2W" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="N2C" to=":C_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w1" to=":C_c0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w1" to="C2N" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="E2C" to=":C_w1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w2" to="C2E" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="S2C" to=":C_w2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w3" to=":C_c1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w3" to="C2S" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="W2C" to=":C_w3" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":E_w0" to="E2C" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="C2E" to=":E_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":N_w0" to="N2C" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="C2N" to=":N_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":S_w0" to="S2C" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="C2S" to=":S_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":W_w0" to="W2C" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="C2W" to=":W_w0" fromLane="0" toLane="0" dir="s" state="M"/>
</net>
