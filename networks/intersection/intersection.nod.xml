<?xml version="1.0" encoding="UTF-8"?>
<!-- Unsignalised four-arm priority junction. The major road runs west-east,
     the minor road (the ego's) south-north. Arms are 250 m long. -->
<nodes>
    <node id="C" x="0.0" y="0.0" type="priority"/>
    <node id="W" x="-250.0" y="0.0" type="dead_end"/>
    <node id="E" x="250.0" y="0.0" type="dead_end"/>
    <node id="S" x="0.0" y="-250.0" type="dead_end"/>
    <node id="N" x="0.0" y="250.0" type="dead_end"/>
</nodes>
