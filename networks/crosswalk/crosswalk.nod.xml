<?xml version="1.0" encoding="UTF-8"?>
<!-- A straight west-east road, 250 m each side of a zebra crossing at node X. -->
<nodes>
    <node id="X" x="0.0" y="0.0" type="priority"/>
    <node id="W" x="-250.0" y="0.0" type="dead_end"/>
    <node id="E" x="250.0" y="0.0" type="dead_end"/>
</nodes>
