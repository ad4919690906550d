<?xml version="1.0" encoding="UTF-8"?>
<!-- The bundled intersection's nodes: an unsignalised four-arm priority
     junction, major road west-east, minor road (the ego's) south-north, 250 m
     arms. -->
<nodes>
    <node id="C" x="0.0" y="0.0" type="priority"/>
    <node id="W" x="-250.0" y="0.0" type="dead_end"/>
    <node id="E" x="250.0" y="0.0" type="dead_end"/>
    <node id="S" x="0.0" y="-250.0" type="dead_end"/>
    <node id="N" x="0.0" y="250.0" type="dead_end"/>
</nodes>
