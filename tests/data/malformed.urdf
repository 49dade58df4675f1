<?xml version="1.0"?>
<!-- Unclosed element: malformed XML. -->
<robot name="broken">
  <link name="base_link">
</robot>
