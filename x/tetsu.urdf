<?xml version='1.0' encoding='utf-8'?>
<robot name="tetsu">
  <material name="m0"><color rgba="0.2 0.36 0.7 1" /></material>
  <material name="m1"><color rgba="0.25 0.27 0.32 1" /></material>
  <material name="m2"><color rgba="0.45 0.46 0.5 1" /></material>
  <material name="m3"><color rgba="0.72 0.74 0.78 1" /></material>
  <link name="WAIST_LINK">
    <inertial><origin xyz="0.0058471761 0 0.1494019934" /><mass value="7.36" /><inertia ixx="0.115134502" ixy="0" ixz="-0.0030382005" iyy="0.0944012019" iyz="0" izz="0.0598289502" /></inertial>
    <visual><geometry><mesh filename="meshes/WAIST_LINK.stl" /></geometry><material name="m3" /></visual>
    <collision><origin xyz="0 0 0.05" /><geometry><box size="0.2 0.3 0.1" /></geometry></collision>
    <collision><origin xyz="0.01 0 0.22" /><geometry><box size="0.16 0.22 0.24" /></geometry></collision>
  </link>
  <link name="RLEG_LINK0">
    <inertial><origin xyz="-0 0 0.035" /><mass value="0.6" /><inertia ixx="0.0004237945" ixy="-0" ixz="0" iyy="0.0004237945" iyz="0" izz="0.0005975889" /></inertial>
    <visual><geometry><mesh filename="meshes/RLEG_LINK0.stl" /></geometry><material name="m0" /></visual>
    <collision><origin xyz="0 0 0.035" rpy="3.1415926536 0 1.5707963268" /><geometry><cylinder radius="0.045" length="0.05" /></geometry></collision>
  </link>
  <link name="RLEG_LINK1">
    <inertial><origin xyz="0 -0 0" /><mass value="0.9" /><inertia ixx="0.0011066462" ixy="-0" ixz="0" iyy="0.0013033231" iyz="-0" izz="0.0013033231" /></inertial>
    <visual><geometry><mesh filename="meshes/RLEG_LINK1.stl" /></geometry><material name="m1" /></visual>
    <collision><origin xyz="0 0 0" rpy="0 1.5707963268 0" /><geometry><cylinder radius="0.05" length="0.1" /></geometry></collision>
  </link>
  <link name="RLEG_LINK2">
    <inertial><origin xyz="0 -0 -0.1208420298" /><mass value="4" /><inertia ixx="0.0418506747" ixy="0" ixz="0" iyy="0.0416271934" iyz="-0" izz="0.006029897" /></inertial>
    <visual><geometry><mesh filename="meshes/RLEG_LINK2.stl" /></geometry><material name="m3" /></visual>
    <collision><origin xyz="0 0 -0.145" rpy="3.1415926536 0 1.5707963268" /><geometry><cylinder radius="0.058" length="0.23" /></geometry></collision>
    <collision><origin xyz="0 0 -0.03" /><geometry><sphere radius="0.058" /></geometry></collision>
    <collision><origin xyz="0 0 -0.26" /><geometry><sphere radius="0.058" /></geometry></collision>
    <collision><origin xyz="0 0 0" rpy="0 -1.5707963268 0" /><geometry><cylinder radius="0.045" length="0.1" /></geometry></collision>
  </link>
  <link name="RLEG_LINK3">
    <inertial><origin xyz="0 0 -0.1106226969" /><mass value="2.6" /><inertia ixx="0.0267468303" ixy="0" ixz="0" iyy="0.0265976749" iyz="0" izz="0.0031957947" /></inertial>
    <visual><geometry><mesh filename="meshes/RLEG_LINK3.stl" /></geometry><material name="m3" /></visual>
    <collision><origin xyz="0 0 0" rpy="0 -1.5707963268 0" /><geometry><cylinder radius="0.05" length="0.1" /></geometry></collision>
    <collision><origin xyz="0 0 -0.15" rpy="3.1415926536 0 1.5707963268" /><geometry><cylinder radius="0.05" length="0.22" /></geometry></collision>
    <collision><origin xyz="0 0 -0.04" /><geometry><sphere radius="0.05" /></geometry></collision>
    <collision><origin xyz="0 0 -0.26" /><geometry><sphere radius="0.05" /></geometry></collision>
  </link>
  <link name="RLEG_LINK4">
    <inertial><origin xyz="-0 -0 0" /><mass value="0.5" /><inertia ixx="0.0004634038" ixy="-0" ixz="0" iyy="0.0003934742" iyz="-0" izz="0.0004634038" /></inertial>
    <visual><geometry><mesh filename="meshes/RLEG_LINK4.stl" /></geometry><material name="m0" /></visual>
    <collision><origin xyz="0 0 0" rpy="0 -1.5707963268 0" /><geometry><cylinder radius="0.04" length="0.08" /></geometry></collision>
  </link>
  <link name="RLEG_LINK5">
    <inertial><origin xyz="0.0134210526 0 -0.0702302632" /><mass value="1.5" /><inertia ixx="0.0030314928" ixy="0" ixz="0.0003476671" iyy="0.006592069" iyz="0" izz="0.0071898393" /></inertial>
    <visual><geometry><mesh filename="meshes/RLEG_LINK5.stl" /></geometry><material name="m1" /></visual>
    <collision><origin xyz="0 0 -0.035" /><geometry><box size="0.1 0.08 0.07" /></geometry></collision>
    <collision><origin xyz="0.02 0 -0.0875" /><geometry><box size="0.24 0.136 0.035" /></geometry></collision>
  </link>
  <link name="LLEG_LINK0">
    <inertial><origin xyz="-0 0 0.035" /><mass value="0.6" /><inertia ixx="0.0004237945" ixy="-0" ixz="0" iyy="0.0004237945" iyz="0" izz="0.0005975889" /></inertial>
    <visual><geometry><mesh filename="meshes/LLEG_LINK0.stl" /></geometry><material name="m0" /></visual>
    <collision><origin xyz="0 0 0.035" rpy="3.1415926536 0 1.5707963268" /><geometry><cylinder radius="0.045" length="0.05" /></geometry></collision>
  </link>
  <link name="LLEG_LINK1">
    <inertial><origin xyz="0 -0 0" /><mass value="0.9" /><inertia ixx="0.0011066462" ixy="-0" ixz="0" iyy="0.0013033231" iyz="-0" izz="0.0013033231" /></inertial>
    <visual><geometry><mesh filename="meshes/LLEG_LINK1.stl" /></geometry><material name="m1" /></visual>
    <collision><origin xyz="0 0 0" rpy="0 1.5707963268 0" /><geometry><cylinder radius="0.05" length="0.1" /></geometry></collision>
  </link>
  <link name="LLEG_LINK2">
    <inertial><origin xyz="0 -0 -0.1208420298" /><mass value="4" /><inertia ixx="0.0418506747" ixy="0" ixz="0" iyy="0.0416271934" iyz="-0" izz="0.006029897" /></inertial>
    <visual><geometry><mesh filename="meshes/LLEG_LINK2.stl" /></geometry><material name="m3" /></visual>
    <collision><origin xyz="0 0 -0.145" rpy="3.1415926536 0 1.5707963268" /><geometry><cylinder radius="0.058" length="0.23" /></geometry></collision>
    <collision><origin xyz="0 0 -0.03" /><geometry><sphere radius="0.058" /></geometry></collision>
    <collision><origin xyz="0 0 -0.26" /><geometry><sphere radius="0.058" /></geometry></collision>
    <collision><origin xyz="0 0 0" rpy="0 -1.5707963268 0" /><geometry><cylinder radius="0.045" length="0.1" /></geometry></collision>
  </link>
  <link name="LLEG_LINK3">
    <inertial><origin xyz="0 0 -0.1106226969" /><mass value="2.6" /><inertia ixx="0.0267468303" ixy="0" ixz="0" iyy="0.0265976749" iyz="0" izz="0.0031957947" /></inertial>
    <visual><geometry><mesh filename="meshes/LLEG_LINK3.stl" /></geometry><material name="m3" /></visual>
    <collision><origin xyz="0 0 0" rpy="0 -1.5707963268 0" /><geometry><cylinder radius="0.05" length="0.1" /></geometry></collision>
    <collision><origin xyz="0 0 -0.15" rpy="3.1415926536 0 1.5707963268" /><geometry><cylinder radius="0.05" length="0.22" /></geometry></collision>
    <collision><origin xyz="0 0 -0.04" /><geometry><sphere radius="0.05" /></geometry></collision>
    <collision><origin xyz="0 0 -0.26" /><geometry><sphere radius="0.05" /></geometry></collision>
  </link>
  <link name="LLEG_LINK4">
    <inertial><origin xyz="-0 -0 0" /><mass value="0.5" /><inertia ixx="0.0004634038" ixy="-0" ixz="0" iyy="0.0003934742" iyz="-0" izz="0.0004634038" /></inertial>
    <visual><geometry><mesh filename="meshes/LLEG_LINK4.stl" /></geometry><material name="m0" /></visual>
    <collision><origin xyz="0 0 0" rpy="0 -1.5707963268 0" /><geometry><cylinder radius="0.04" length="0.08" /></geometry></collision>
  </link>
  <link name="LLEG_LINK5">
    <inertial><origin xyz="0.0134210526 0 -0.0702302632" /><mass value="1.5" /><inertia ixx="0.0030314928" ixy="0" ixz="0.0003476671" iyy="0.006592069" iyz="0" izz="0.0071898393" /></inertial>
    <visual><geometry><mesh filename="meshes/LLEG_LINK5.stl" /></geometry><material name="m1" /></visual>
    <collision><origin xyz="0 0 -0.035" /><geometry><box size="0.1 0.08 0.07" /></geometry></collision>
    <collision><origin xyz="0.02 0 -0.0875" /><geometry><box size="0.24 0.136 0.035" /></geometry></collision>
  </link>
  <link name="CHEST_LINK0">
    <inertial><origin xyz="0 -0 0" /><mass value="1" /><inertia ixx="0.0015050147" ixy="0" ixz="0" iyy="0.0015050147" iyz="0" izz="0.0024100295" /></inertial>
    <visual><geometry><mesh filename="meshes/CHEST_LINK0.stl" /></geometry><material name="m0" /></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 -1.5707963268" /><geometry><cylinder radius="0.07" length="0.06" /></geometry></collision>
  </link>
  <link name="CHEST_LINK1">
    <inertial><origin xyz="-0.0321453474 0 0.1451819675" /><mass value="16.2" /><inertia ixx="0.2757189656" ixy="-0" ixz="-0.0026985336" iyy="0.199341679" iyz="0" izz="0.2865788623" /></inertial>
    <visual><geometry><mesh filename="meshes/CHEST_LINK1.stl" /></geometry><material name="m3" /></visual>
    <collision><origin xyz="-0.01 0 0.14" /><geometry><box size="0.26 0.36 0.28" /></geometry></collision>
    <collision><origin xyz="-0.13 0 0.14" /><geometry><box size="0.1 0.3 0.24" /></geometry></collision>
    <collision><origin xyz="0 0 0.19" rpy="0 -1.5707963268 0" /><geometry><cylinder radius="0.05" length="0.5" /></geometry></collision>
  </link>
  <link name="HEAD_LINK0">
    <inertial><origin xyz="-0 -0 0.025" /><mass value="0.3" /><inertia ixx="0.0001805423" ixy="0" ixz="0" iyy="0.0001805423" iyz="0" izz="0.0002360845" /></inertial>
    <visual><geometry><mesh filename="meshes/HEAD_LINK0.stl" /></geometry><material name="m1" /></visual>
    <collision><origin xyz="0 0 0.025" rpy="0 0 -1.5707963268" /><geometry><cylinder radius="0.04" length="0.05" /></geometry></collision>
  </link>
  <link name="HEAD_LINK1">
    <inertial><origin xyz="0.0129001673 0 0.1103625209" /><mass value="2" /><inertia ixx="0.0094404325" ixy="0" ixz="-5.59006e-05" iyy="0.0108832127" iyz="0" izz="0.0098709825" /></inertial>
    <visual><geometry><mesh filename="meshes/HEAD_LINK1.stl" /></geometry><material name="m3" /></visual>
    <collision><origin xyz="0.01 0 0.11" /><geometry><box size="0.18 0.16 0.18" /></geometry></collision>
    <collision><origin xyz="0.09 0 0.12" /><geometry><box size="0.03 0.13 0.05" /></geometry></collision>
  </link>
  <link name="RARM_LINK0">
    <inertial><origin xyz="-0 0 0" /><mass value="0.7" /><inertia ixx="0.0011040718" ixy="-0" ixz="-0" iyy="0.001041477" iyz="-0" izz="0.0011040718" /></inertial>
    <visual><geometry><mesh filename="meshes/RARM_LINK0.stl" /></geometry><material name="m0" /></visual>
    <collision><origin xyz="0 0 0" rpy="0 -1.5707963268 0" /><geometry><cylinder radius="0.055" length="0.1" /></geometry></collision>
  </link>
  <link name="RARM_LINK1">
    <inertial><origin xyz="0 -0 -0" /><mass value="0.8" /><inertia ixx="0.0011259199" ixy="-0" ixz="0" iyy="0.0011259199" iyz="0" izz="0.0011259199" /></inertial>
    <visual><geometry><mesh filename="meshes/RARM_LINK1.stl" /></geometry><material name="m1" /></visual>
    <collision><origin xyz="0 0 0" /><geometry><sphere radius="0.06" /></geometry></collision>
  </link>
  <link name="RARM_LINK2">
    <inertial><origin xyz="0 0 -0.125" /><mass value="1.2" /><inertia ixx="0.0064161487" ixy="0" ixz="0" iyy="0.0064161487" iyz="-0" izz="0.0013668041" /></inertial>
    <visual><geometry><mesh filename="meshes/RARM_LINK2.stl" /></geometry><material name="m3" /></visual>
    <collision><origin xyz="0 0 -0.125" rpy="3.1415926536 0 1.5707963268" /><geometry><cylinder radius="0.05" length="0.17" /></geometry></collision>
    <collision><origin xyz="0 0 -0.04" /><geometry><sphere radius="0.05" /></geometry></collision>
    <collision><origin xyz="0 0 -0.21" /><geometry><sphere radius="0.05" /></geometry></collision>
  </link>
  <link name="RARM_LINK3">
    <inertial><origin xyz="-0 0 -0.0435168669" /><mass value="0.8" /><inertia ixx="0.0025352962" ixy="0" ixz="0" iyy="0.002475853" iyz="-0" izz="0.0007586667" /></inertial>
    <visual><geometry><mesh filename="meshes/RARM_LINK3.stl" /></geometry><material name="m3" /></visual>
    <collision><origin xyz="0 0 0" rpy="0 -1.5707963268 0" /><geometry><cylinder radius="0.045" length="0.09" /></geometry></collision>
    <collision><origin xyz="0 0 -0.075" rpy="3.1415926536 0 1.5707963268" /><geometry><cylinder radius="0.042" length="0.09" /></geometry></collision>
    <collision><origin xyz="0 0 -0.03" /><geometry><sphere radius="0.042" /></geometry></collision>
    <collision><origin xyz="0 0 -0.12" /><geometry><sphere radius="0.042" /></geometry></collision>
  </link>
  <link name="RARM_LINK4">
    <inertial><origin xyz="-0 0 -0.1" /><mass value="0.7" /><inertia ixx="0.0040472979" ixy="0" ixz="0" iyy="0.0040472979" iyz="-0" izz="0.0005181868" /></inertial>
    <visual><geometry><mesh filename="meshes/RARM_LINK4.stl" /></geometry><material name="m3" /></visual>
    <collision><origin xyz="0 0 -0.1" rpy="3.1415926536 0 1.5707963268" /><geometry><cylinder radius="0.04" length="0.2" /></geometry></collision>
    <collision><origin xyz="0 0 0" /><geometry><sphere radius="0.04" /></geometry></collision>
    <collision><origin xyz="0 0 -0.2" /><geometry><sphere radius="0.04" /></geometry></collision>
  </link>
  <link name="RARM_LINK5">
    <inertial><origin xyz="0.0009376374 -0 -0.0664104321" /><mass value="0.9" /><inertia ixx="0.0035041031" ixy="-0" ixz="-5.4096e-06" iyy="0.0035511865" iyz="0" izz="0.0006052607" /></inertial>
    <visual><geometry><mesh filename="meshes/RARM_LINK5.stl" /></geometry><material name="m1" /></visual>
    <collision><origin xyz="0 0 0" rpy="0 -1.5707963268 0" /><geometry><cylinder radius="0.035" length="0.07" /></geometry></collision>
    <collision><origin xyz="0.005 0 -0.06" rpy="3.1415926536 0 1.5707963268" /><geometry><cylinder radius="0.038" length="0.03" /></geometry></collision>
    <collision><origin xyz="0 0 -0.125" /><geometry><box size="0.07 0.05 0.09" /></geometry></collision>
  </link>
  <link name="RARM_LINK6">
    <inertial><origin xyz="0 0 -0.045" /><mass value="0.15" /><inertia ixx="0.00012125" ixy="0" ixz="0" iyy="0.00010625" iyz="0" izz="2.5e-05" /></inertial>
    <visual><geometry><mesh filename="meshes/RARM_LINK6.stl" /></geometry><material name="m0" /></visual>
    <collision><origin xyz="0 0 -0.045" /><geometry><box size="0.02 0.04 0.09" /></geometry></collision>
  </link>
  <link name="LARM_LINK0">
    <inertial><origin xyz="-0 0 0" /><mass value="0.7" /><inertia ixx="0.0011040718" ixy="-0" ixz="-0" iyy="0.001041477" iyz="-0" izz="0.0011040718" /></inertial>
    <visual><geometry><mesh filename="meshes/LARM_LINK0.stl" /></geometry><material name="m0" /></visual>
    <collision><origin xyz="0 0 0" rpy="0 -1.5707963268 0" /><geometry><cylinder radius="0.055" length="0.1" /></geometry></collision>
  </link>
  <link name="LARM_LINK1">
    <inertial><origin xyz="0 -0 -0" /><mass value="0.8" /><inertia ixx="0.0011259199" ixy="-0" ixz="0" iyy="0.0011259199" iyz="0" izz="0.0011259199" /></inertial>
    <visual><geometry><mesh filename="meshes/LARM_LINK1.stl" /></geometry><material name="m1" /></visual>
    <collision><origin xyz="0 0 0" /><geometry><sphere radius="0.06" /></geometry></collision>
  </link>
  <link name="LARM_LINK2">
    <inertial><origin xyz="0 0 -0.125" /><mass value="1.2" /><inertia ixx="0.0064161487" ixy="0" ixz="0" iyy="0.0064161487" iyz="-0" izz="0.0013668041" /></inertial>
    <visual><geometry><mesh filename="meshes/LARM_LINK2.stl" /></geometry><material name="m3" /></visual>
    <collision><origin xyz="0 0 -0.125" rpy="3.1415926536 0 1.5707963268" /><geometry><cylinder radius="0.05" length="0.17" /></geometry></collision>
    <collision><origin xyz="0 0 -0.04" /><geometry><sphere radius="0.05" /></geometry></collision>
    <collision><origin xyz="0 0 -0.21" /><geometry><sphere radius="0.05" /></geometry></collision>
  </link>
  <link name="LARM_LINK3">
    <inertial><origin xyz="-0 0 -0.0435168669" /><mass value="0.8" /><inertia ixx="0.0025352962" ixy="0" ixz="0" iyy="0.002475853" iyz="-0" izz="0.0007586667" /></inertial>
    <visual><geometry><mesh filename="meshes/LARM_LINK3.stl" /></geometry><material name="m3" /></visual>
    <collision><origin xyz="0 0 0" rpy="0 -1.5707963268 0" /><geometry><cylinder radius="0.045" length="0.09" /></geometry></collision>
    <collision><origin xyz="0 0 -0.075" rpy="3.1415926536 0 1.5707963268" /><geometry><cylinder radius="0.042" length="0.09" /></geometry></collision>
    <collision><origin xyz="0 0 -0.03" /><geometry><sphere radius="0.042" /></geometry></collision>
    <collision><origin xyz="0 0 -0.12" /><geometry><sphere radius="0.042" /></geometry></collision>
  </link>
  <link name="LARM_LINK4">
    <inertial><origin xyz="-0 0 -0.1" /><mass value="0.7" /><inertia ixx="0.0040472979" ixy="0" ixz="0" iyy="0.0040472979" iyz="-0" izz="0.0005181868" /></inertial>
    <visual><geometry><mesh filename="meshes/LARM_LINK4.stl" /></geometry><material name="m3" /></visual>
    <collision><origin xyz="0 0 -0.1" rpy="3.1415926536 0 1.5707963268" /><geometry><cylinder radius="0.04" length="0.2" /></geometry></collision>
    <collision><origin xyz="0 0 0" /><geometry><sphere radius="0.04" /></geometry></collision>
    <collision><origin xyz="0 0 -0.2" /><geometry><sphere radius="0.04" /></geometry></collision>
  </link>
  <link name="LARM_LINK5">
    <inertial><origin xyz="0.0009376374 -0 -0.0664104321" /><mass value="0.9" /><inertia ixx="0.0035041031" ixy="-0" ixz="-5.4096e-06" iyy="0.0035511865" iyz="0" izz="0.0006052607" /></inertial>
    <visual><geometry><mesh filename="meshes/LARM_LINK5.stl" /></geometry><material name="m1" /></visual>
    <collision><origin xyz="0 0 0" rpy="0 -1.5707963268 0" /><geometry><cylinder radius="0.035" length="0.07" /></geometry></collision>
    <collision><origin xyz="0.005 0 -0.06" rpy="3.1415926536 0 1.5707963268" /><geometry><cylinder radius="0.038" length="0.03" /></geometry></collision>
    <collision><origin xyz="0 0 -0.125" /><geometry><box size="0.07 0.05 0.09" /></geometry></collision>
  </link>
  <link name="LARM_LINK6">
    <inertial><origin xyz="0 0 -0.045" /><mass value="0.15" /><inertia ixx="0.00012125" ixy="0" ixz="0" iyy="0.00010625" iyz="0" izz="2.5e-05" /></inertial>
    <visual><geometry><mesh filename="meshes/LARM_LINK6.stl" /></geometry><material name="m0" /></visual>
    <collision><origin xyz="0 0 -0.045" /><geometry><box size="0.02 0.04 0.09" /></geometry></collision>
  </link>
  <link name="HAMMER_LINK">
    <inertial><origin xyz="0.1428932781 -0 -0.0024657369" /><mass value="0.44" /><inertia ixx="0.000745184" ixy="0" ixz="-0.0010720303" iyy="0.003389904" iyz="0" izz="0.0026841569" /></inertial>
    <visual><geometry><mesh filename="meshes/HAMMER_LINK.stl" /></geometry><material name="m2" /></visual>
    <collision><origin xyz="0.135 0 0" rpy="0 1.5707963268 0" /><geometry><cylinder radius="0.011" length="0.19" /></geometry></collision>
    <collision><origin xyz="0.23 0 0.0375" rpy="3.1415926536 0 1.5707963268" /><geometry><cylinder radius="0.017" length="0.075" /></geometry></collision>
    <collision><origin xyz="0.055 0 -0.05" /><geometry><box size="0.03 0.02 0.1" /></geometry></collision>
  </link>
  <link name="rfsensor" />
  <link name="rsole" />
  <link name="lfsensor" />
  <link name="lsole" />
  <link name="rhsensor" />
  <link name="lhsensor" />
  <link name="hammer_head" />
  <link name="gsensor" />
  <link name="gyrometer" />
  <joint name="RLEG_JOINT0" type="revolute">
    <parent link="WAIST_LINK" /><child link="RLEG_LINK0" />
    <origin xyz="0 -0.095 0" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-0.7853981633974483" upper="0.5235987755982988" velocity="3" effort="150" />
  </joint>
  <joint name="RLEG_JOINT1" type="revolute">
    <parent link="RLEG_LINK0" /><child link="RLEG_LINK1" />
    <origin xyz="0 0 0" rpy="0 0 0" />
    <axis xyz="1 0 0" />
    <limit lower="-0.6108652381980153" upper="0.3490658503988659" velocity="3" effort="200" />
  </joint>
  <joint name="RLEG_JOINT2" type="revolute">
    <parent link="RLEG_LINK1" /><child link="RLEG_LINK2" />
    <origin xyz="0 0 0" rpy="0 0 0" />
    <axis xyz="0 1 0" />
    <limit lower="-2.181661564992912" upper="0.7330382858376184" velocity="4" effort="250" />
  </joint>
  <joint name="RLEG_JOINT3" type="revolute">
    <parent link="RLEG_LINK2" /><child link="RLEG_LINK3" />
    <origin xyz="0 0 -0.3" rpy="0 0 0" />
    <axis xyz="0 1 0" />
    <limit lower="-0.03490658503988659" upper="2.6179938779914944" velocity="4.5" effort="300" />
  </joint>
  <joint name="RLEG_JOINT4" type="revolute">
    <parent link="RLEG_LINK3" /><child link="RLEG_LINK4" />
    <origin xyz="0 0 -0.3" rpy="0 0 0" />
    <axis xyz="0 1 0" />
    <limit lower="-1.3089969389957472" upper="0.7330382858376184" velocity="4" effort="200" />
  </joint>
  <joint name="RLEG_JOINT5" type="revolute">
    <parent link="RLEG_LINK4" /><child link="RLEG_LINK5" />
    <origin xyz="0 0 0" rpy="0 0 0" />
    <axis xyz="1 0 0" />
    <limit lower="-0.3490658503988659" upper="0.6108652381980153" velocity="3" effort="150" />
  </joint>
  <joint name="LLEG_JOINT0" type="revolute">
    <parent link="WAIST_LINK" /><child link="LLEG_LINK0" />
    <origin xyz="0 0.095 0" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-0.5235987755982988" upper="0.7853981633974483" velocity="3" effort="150" />
  </joint>
  <joint name="LLEG_JOINT1" type="revolute">
    <parent link="LLEG_LINK0" /><child link="LLEG_LINK1" />
    <origin xyz="0 0 0" rpy="0 0 0" />
    <axis xyz="1 0 0" />
    <limit lower="-0.3490658503988659" upper="0.6108652381980153" velocity="3" effort="200" />
  </joint>
  <joint name="LLEG_JOINT2" type="revolute">
    <parent link="LLEG_LINK1" /><child link="LLEG_LINK2" />
    <origin xyz="0 0 0" rpy="0 0 0" />
    <axis xyz="0 1 0" />
    <limit lower="-2.181661564992912" upper="0.7330382858376184" velocity="4" effort="250" />
  </joint>
  <joint name="LLEG_JOINT3" type="revolute">
    <parent link="LLEG_LINK2" /><child link="LLEG_LINK3" />
    <origin xyz="0 0 -0.3" rpy="0 0 0" />
    <axis xyz="0 1 0" />
    <limit lower="-0.03490658503988659" upper="2.6179938779914944" velocity="4.5" effort="300" />
  </joint>
  <joint name="LLEG_JOINT4" type="revolute">
    <parent link="LLEG_LINK3" /><child link="LLEG_LINK4" />
    <origin xyz="0 0 -0.3" rpy="0 0 0" />
    <axis xyz="0 1 0" />
    <limit lower="-1.3089969389957472" upper="0.7330382858376184" velocity="4" effort="200" />
  </joint>
  <joint name="LLEG_JOINT5" type="revolute">
    <parent link="LLEG_LINK4" /><child link="LLEG_LINK5" />
    <origin xyz="0 0 0" rpy="0 0 0" />
    <axis xyz="1 0 0" />
    <limit lower="-0.6108652381980153" upper="0.3490658503988659" velocity="3" effort="150" />
  </joint>
  <joint name="CHEST_JOINT0" type="revolute">
    <parent link="WAIST_LINK" /><child link="CHEST_LINK0" />
    <origin xyz="0.032 0 0.3507" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-0.7853981633974483" upper="0.7853981633974483" velocity="3" effort="150" />
  </joint>
  <joint name="CHEST_JOINT1" type="revolute">
    <parent link="CHEST_LINK0" /><child link="CHEST_LINK1" />
    <origin xyz="0 0 0" rpy="0 0 0" />
    <axis xyz="0 1 0" />
    <limit lower="-0.08726646259971647" upper="1.0471975511965976" velocity="3" effort="200" />
  </joint>
  <joint name="HEAD_JOINT0" type="revolute">
    <parent link="CHEST_LINK1" /><child link="HEAD_LINK0" />
    <origin xyz="-0.007 0 0.2837" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-0.7853981633974483" upper="0.7853981633974483" velocity="4" effort="20" />
  </joint>
  <joint name="HEAD_JOINT1" type="revolute">
    <parent link="HEAD_LINK0" /><child link="HEAD_LINK1" />
    <origin xyz="0 0 0" rpy="0 0 0" />
    <axis xyz="0 1 0" />
    <limit lower="-0.5235987755982988" upper="0.7853981633974483" velocity="4" effort="20" />
  </joint>
  <joint name="RARM_JOINT0" type="revolute">
    <parent link="CHEST_LINK1" /><child link="RARM_LINK0" />
    <origin xyz="0 -0.25 0.19" rpy="0 0 0" />
    <axis xyz="0 1 0" />
    <limit lower="-3.141592653589793" upper="1.0471975511965976" velocity="4.5" effort="80" />
  </joint>
  <joint name="RARM_JOINT1" type="revolute">
    <parent link="RARM_LINK0" /><child link="RARM_LINK1" />
    <origin xyz="0 0 0" rpy="0 0 0" />
    <axis xyz="1 0 0" />
    <limit lower="-1.6580627893946132" upper="0.17453292519943295" velocity="4.5" effort="80" />
  </joint>
  <joint name="RARM_JOINT2" type="revolute">
    <parent link="RARM_LINK1" /><child link="RARM_LINK2" />
    <origin xyz="0 0 0" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-1.6057029118347832" upper="1.6057029118347832" velocity="5" effort="50" />
  </joint>
  <joint name="RARM_JOINT3" type="revolute">
    <parent link="RARM_LINK2" /><child link="RARM_LINK3" />
    <origin xyz="0 0 -0.25" rpy="0 0 0" />
    <axis xyz="0 1 0" />
    <limit lower="-2.3911010752322315" upper="0.03490658503988659" velocity="5" effort="60" />
  </joint>
  <joint name="RARM_JOINT4" type="revolute">
    <parent link="RARM_LINK3" /><child link="RARM_LINK4" />
    <origin xyz="0 0 0" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-1.6057029118347832" upper="1.6057029118347832" velocity="5.5" effort="30" />
  </joint>
  <joint name="RARM_JOINT5" type="revolute">
    <parent link="RARM_LINK4" /><child link="RARM_LINK5" />
    <origin xyz="0 0 -0.25" rpy="0 0 0" />
    <axis xyz="0 1 0" />
    <limit lower="-1.6057029118347832" upper="1.6057029118347832" velocity="5.5" effort="30" />
  </joint>
  <joint name="RARM_JOINT6" type="revolute">
    <parent link="RARM_LINK5" /><child link="RARM_LINK6" />
    <origin xyz="0.045 0 -0.09" rpy="0 0 0" />
    <axis xyz="0 1 0" />
    <limit lower="-1.0000003575641672" upper="1.0000003575641672" velocity="3" effort="10" />
  </joint>
  <joint name="LARM_JOINT0" type="revolute">
    <parent link="CHEST_LINK1" /><child link="LARM_LINK0" />
    <origin xyz="0 0.25 0.19" rpy="0 0 0" />
    <axis xyz="0 1 0" />
    <limit lower="-3.141592653589793" upper="1.0471975511965976" velocity="4.5" effort="80" />
  </joint>
  <joint name="LARM_JOINT1" type="revolute">
    <parent link="LARM_LINK0" /><child link="LARM_LINK1" />
    <origin xyz="0 0 0" rpy="0 0 0" />
    <axis xyz="1 0 0" />
    <limit lower="-0.17453292519943295" upper="1.6580627893946132" velocity="4.5" effort="80" />
  </joint>
  <joint name="LARM_JOINT2" type="revolute">
    <parent link="LARM_LINK1" /><child link="LARM_LINK2" />
    <origin xyz="0 0 0" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-1.6057029118347832" upper="1.6057029118347832" velocity="5" effort="50" />
  </joint>
  <joint name="LARM_JOINT3" type="revolute">
    <parent link="LARM_LINK2" /><child link="LARM_LINK3" />
    <origin xyz="0 0 -0.25" rpy="0 0 0" />
    <axis xyz="0 1 0" />
    <limit lower="-2.3911010752322315" upper="0.03490658503988659" velocity="5" effort="60" />
  </joint>
  <joint name="LARM_JOINT4" type="revolute">
    <parent link="LARM_LINK3" /><child link="LARM_LINK4" />
    <origin xyz="0 0 0" rpy="0 0 0" />
    <axis xyz="0 0 1" />
    <limit lower="-1.6057029118347832" upper="1.6057029118347832" velocity="5.5" effort="30" />
  </joint>
  <joint name="LARM_JOINT5" type="revolute">
    <parent link="LARM_LINK4" /><child link="LARM_LINK5" />
    <origin xyz="0 0 -0.25" rpy="0 0 0" />
    <axis xyz="0 1 0" />
    <limit lower="-1.6057029118347832" upper="1.6057029118347832" velocity="5.5" effort="30" />
  </joint>
  <joint name="LARM_JOINT6" type="revolute">
    <parent link="LARM_LINK5" /><child link="LARM_LINK6" />
    <origin xyz="0.045 0 -0.09" rpy="0 0 0" />
    <axis xyz="0 1 0" />
    <limit lower="-1.0000003575641672" upper="1.0000003575641672" velocity="3" effort="10" />
  </joint>
  <joint name="HAMMER_JOINT" type="fixed">
    <parent link="RARM_LINK5" /><child link="HAMMER_LINK" />
    <origin xyz="0 0 0" rpy="0 0 0" />
  </joint>
  <joint name="rfsensor_joint" type="fixed">
    <parent link="RLEG_LINK5" /><child link="rfsensor" />
    <origin xyz="0 0 -0.07" rpy="0 0 0" />
  </joint>
  <joint name="rsole_joint" type="fixed">
    <parent link="RLEG_LINK5" /><child link="rsole" />
    <origin xyz="0.02 0 -0.105" rpy="0 0 0" />
  </joint>
  <joint name="lfsensor_joint" type="fixed">
    <parent link="LLEG_LINK5" /><child link="lfsensor" />
    <origin xyz="0 0 -0.07" rpy="0 0 0" />
  </joint>
  <joint name="lsole_joint" type="fixed">
    <parent link="LLEG_LINK5" /><child link="lsole" />
    <origin xyz="0.02 0 -0.105" rpy="0 0 0" />
  </joint>
  <joint name="rhsensor_joint" type="fixed">
    <parent link="RARM_LINK5" /><child link="rhsensor" />
    <origin xyz="0.005 0 -0.05925" rpy="0 0 0" />
  </joint>
  <joint name="lhsensor_joint" type="fixed">
    <parent link="LARM_LINK5" /><child link="lhsensor" />
    <origin xyz="0.005 0 -0.05925" rpy="0 0 0" />
  </joint>
  <joint name="hammer_head_joint" type="fixed">
    <parent link="HAMMER_LINK" /><child link="hammer_head" />
    <origin xyz="0.23 0 0" rpy="3.141592653589793 0 0" />
  </joint>
  <joint name="gsensor_joint" type="fixed">
    <parent link="CHEST_LINK1" /><child link="gsensor" />
    <origin xyz="-0.13 0 0.118" rpy="0 0 0" />
  </joint>
  <joint name="gyrometer_joint" type="fixed">
    <parent link="CHEST_LINK1" /><child link="gyrometer" />
    <origin xyz="-0.13 0 0.118" rpy="0 0 0" />
  </joint>
</robot>