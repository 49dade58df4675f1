<?xml version="1.0"?>
<!-- Well-formed XML that is not a URDF. -->
<sdf version="1.6"><model name="x"/></sdf>
