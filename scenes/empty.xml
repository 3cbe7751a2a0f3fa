<mujoco model="empty">
  <include file="common/base.xml"/>
  <worldbody>
    <include file="common/tabletop.xml"/>
  </worldbody>
</mujoco>
