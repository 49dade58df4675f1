<?xml version="1.0"?>
<!DOCTYPE robot [
  <!ENTITY len "1.0">
]>
<!-- A DOCTYPE with an entity: refused, never expanded. -->
<robot name="doctype">
  <link name="base_link"/>
  <joint name="j1" type="revolute">
    <parent link="base_link"/>
    <child link="l1"/>
    <origin xyz="&len; 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="l1"/>
</robot>
