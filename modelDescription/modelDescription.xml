<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="SphericalRobot"
  guid="{0a9e93e7-3562-f417-5ebf-b1e23fc85f44}"
  description="Pendulum-driven spherical robot: exact nonholonomic dynamics (spherebot plant)"
  generationTool="spherebot xtask 0.1.0"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <ModelExchange
    modelIdentifier="SphericalRobot"
    needsExecutionTool="false"
    completedIntegratorStepNotNeeded="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="true"/>
  <CoSimulation
    modelIdentifier="SphericalRobot"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="true"/>
  <UnitDefinitions>
    <Unit name="1">
      <BaseUnit/>
    </Unit>
    <Unit name="J">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="N.m.s">
      <BaseUnit kg="1" m="2" s="-1"/>
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="m">
      <BaseUnit m="1"/>
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
    </Unit>
    <Unit name="rad/s2">
      <BaseUnit s="-2" rad="1"/>
    </Unit>
    <Unit name="1/s">
      <BaseUnit s="-1"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusWarning" description="warnings: the contact force says the model's assumptions are violated"/>
    <Category name="logStatusDiscard" description="a step was discarded: integrator failure"/>
    <Category name="logStatusError" description="errors: illegal calls, bad arguments, invalid parameters"/>
    <Category name="logStatusFatal" description="fatal errors (never raised: a panic is confined to its instance and reported as an error)"/>
    <Category name="logCalls" description="a trace of every FMI call (debug)"/>
    <Category name="logAll" description="all of the above"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="10.0" tolerance="1e-10" stepSize="0.01"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="tau_drive" valueReference="0" causality="input" variability="continuous" description="drive torque, N.m (paper tau_alpha): +tau on the shell, -tau on the gimbal, about the axle">
      <Real unit="N.m" start="0.0"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="tau_steer" valueReference="1" causality="input" variability="continuous" description="steer torque, N.m (paper tau_beta): +tau on the pendulum, -tau on the gimbal, about the gimbal's x axis">
      <Real unit="N.m" start="0.0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="x" valueReference="100" causality="output" variability="continuous" description="x of the shell centre C (paper X_c)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="y" valueReference="101" causality="output" variability="continuous" description="y of the shell centre C (paper Y_c)">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="heading" valueReference="102" causality="output" variability="continuous" description="heading (paper phi)">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="lean" valueReference="103" causality="output" variability="continuous" description="lean (paper u)">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="spin" valueReference="104" causality="output" variability="continuous" description="shell spin about the axle (paper v)">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="swing" valueReference="105" causality="output" variability="continuous" description="gimbal swing about the axle, from B (paper alpha)">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="tilt" valueReference="106" causality="output" variability="continuous" description="pendulum tilt relative to the gimbal (paper beta)">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="heading_rate" valueReference="107" causality="output" variability="continuous" description="heading rate">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="lean_rate" valueReference="108" causality="output" variability="continuous" description="lean rate">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="spin_rate" valueReference="109" causality="output" variability="continuous" description="spin rate">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="swing_rate" valueReference="110" causality="output" variability="continuous" description="swing rate">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="tilt_rate" valueReference="111" causality="output" variability="continuous" description="tilt rate">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="vx" valueReference="112" causality="output" variability="continuous" description="x velocity of the shell centre">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="vy" valueReference="113" causality="output" variability="continuous" description="y velocity of the shell centre">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="q_w" valueReference="114" causality="output" variability="continuous" description="shell orientation quaternion Rz(heading)Rx(lean)Ry(spin), w">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="q_x" valueReference="115" causality="output" variability="continuous" description="shell orientation quaternion, x">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="q_y" valueReference="116" causality="output" variability="continuous" description="shell orientation quaternion, y">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="q_z" valueReference="117" causality="output" variability="continuous" description="shell orientation quaternion, z">
      <Real unit="1"/>
    </ScalarVariable>
    <!-- index 21 -->
    <ScalarVariable name="pendulum_x" valueReference="118" causality="output" variability="continuous" description="x of the pendulum's centre of mass">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 22 -->
    <ScalarVariable name="pendulum_y" valueReference="119" causality="output" variability="continuous" description="y of the pendulum's centre of mass">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 23 -->
    <ScalarVariable name="pendulum_z" valueReference="120" causality="output" variability="continuous" description="height of the pendulum's centre of mass">
      <Real unit="m"/>
    </ScalarVariable>
    <!-- index 24 -->
    <ScalarVariable name="energy" valueReference="121" causality="output" variability="continuous" description="total energy T + P (zero at rest with the pendulum at the height of C)">
      <Real unit="J"/>
    </ScalarVariable>
    <!-- index 25 -->
    <ScalarVariable name="contact_fx" valueReference="122" causality="output" variability="continuous" description="ground force on the shell, x">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 26 -->
    <ScalarVariable name="contact_fy" valueReference="123" causality="output" variability="continuous" description="ground force on the shell, y">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 27 -->
    <ScalarVariable name="contact_fz" valueReference="124" causality="output" variability="continuous" description="ground force on the shell, z (normal force)">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 28 -->
    <ScalarVariable name="drive_angle" valueReference="125" causality="output" variability="continuous" description="drive encoder: the shell relative to the gimbal about the axle">
      <Real unit="rad"/>
    </ScalarVariable>
    <!-- index 29 -->
    <ScalarVariable name="drive_rate" valueReference="126" causality="output" variability="continuous" description="drive encoder rate">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 30 -->
    <ScalarVariable name="shell_wx" valueReference="127" causality="output" variability="continuous" description="shell angular velocity, world x">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 31 -->
    <ScalarVariable name="shell_wy" valueReference="128" causality="output" variability="continuous" description="shell angular velocity, world y">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 32 -->
    <ScalarVariable name="shell_wz" valueReference="129" causality="output" variability="continuous" description="shell angular velocity, world z">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 33 -->
    <ScalarVariable name="imu_wx" valueReference="130" causality="output" variability="continuous" description="gyroscope on the gimbal: gimbal angular velocity, gimbal x">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 34 -->
    <ScalarVariable name="imu_wy" valueReference="131" causality="output" variability="continuous" description="gyroscope on the gimbal: gimbal angular velocity, gimbal y (the axle)">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 35 -->
    <ScalarVariable name="imu_wz" valueReference="132" causality="output" variability="continuous" description="gyroscope on the gimbal: gimbal angular velocity, gimbal z">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 36 -->
    <ScalarVariable name="imu_ax" valueReference="133" causality="output" variability="continuous" description="accelerometer on the gimbal at C: specific force, gimbal x">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- index 37 -->
    <ScalarVariable name="imu_ay" valueReference="134" causality="output" variability="continuous" description="accelerometer on the gimbal at C: specific force, gimbal y">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- index 38 -->
    <ScalarVariable name="imu_az" valueReference="135" causality="output" variability="continuous" description="accelerometer on the gimbal at C: specific force, gimbal z">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <!-- index 39 -->
    <ScalarVariable name="R" valueReference="200" causality="parameter" variability="fixed" initial="exact" description="shell radius (paper R)">
      <Real unit="m" start="0.3"/>
    </ScalarVariable>
    <!-- index 40 -->
    <ScalarVariable name="l" valueReference="201" causality="parameter" variability="fixed" initial="exact" description="distance from the shell centre to the pendulum's centre of mass (paper l)">
      <Real unit="m" start="0.15"/>
    </ScalarVariable>
    <!-- index 41 -->
    <ScalarVariable name="m_shell" valueReference="202" causality="parameter" variability="fixed" initial="exact" description="shell mass">
      <Real unit="kg" start="8.333333333333334"/>
    </ScalarVariable>
    <!-- index 42 -->
    <ScalarVariable name="m_gimbal" valueReference="203" causality="parameter" variability="fixed" initial="exact" description="gimbal mass (centre of mass at the shell centre)">
      <Real unit="kg" start="10.666666666666666"/>
    </ScalarVariable>
    <!-- index 43 -->
    <ScalarVariable name="m_pendulum" valueReference="204" causality="parameter" variability="fixed" initial="exact" description="pendulum (counter-weight) mass">
      <Real unit="kg" start="6.0"/>
    </ScalarVariable>
    <!-- index 44 -->
    <ScalarVariable name="I_shell" valueReference="205" causality="parameter" variability="fixed" initial="exact" description="shell central moment of inertia, isotropic (paper I_s)">
      <Real unit="kg.m2" start="0.3"/>
    </ScalarVariable>
    <!-- index 45 -->
    <ScalarVariable name="I_gimbal_x" valueReference="206" causality="parameter" variability="fixed" initial="exact" description="gimbal central inertia about its x axis">
      <Real unit="kg.m2" start="0.1"/>
    </ScalarVariable>
    <!-- index 46 -->
    <ScalarVariable name="I_gimbal_y" valueReference="207" causality="parameter" variability="fixed" initial="exact" description="gimbal central inertia about its y axis (the axle)">
      <Real unit="kg.m2" start="0.1"/>
    </ScalarVariable>
    <!-- index 47 -->
    <ScalarVariable name="I_gimbal_z" valueReference="208" causality="parameter" variability="fixed" initial="exact" description="gimbal central inertia about its z axis">
      <Real unit="kg.m2" start="0.1"/>
    </ScalarVariable>
    <!-- index 48 -->
    <ScalarVariable name="I_pendulum_x" valueReference="209" causality="parameter" variability="fixed" initial="exact" description="pendulum inertia about its centre of mass, x axis (the tilt axis)">
      <Real unit="kg.m2" start="0.1"/>
    </ScalarVariable>
    <!-- index 49 -->
    <ScalarVariable name="I_pendulum_y" valueReference="210" causality="parameter" variability="fixed" initial="exact" description="pendulum inertia about its centre of mass, y axis">
      <Real unit="kg.m2" start="0.1"/>
    </ScalarVariable>
    <!-- index 50 -->
    <ScalarVariable name="I_pendulum_z" valueReference="211" causality="parameter" variability="fixed" initial="exact" description="pendulum inertia about its centre of mass, z axis (along the rod)">
      <Real unit="kg.m2" start="0.1"/>
    </ScalarVariable>
    <!-- index 51 -->
    <ScalarVariable name="g" valueReference="212" causality="parameter" variability="fixed" initial="exact" description="gravitational acceleration">
      <Real unit="m/s2" start="9.81"/>
    </ScalarVariable>
    <!-- index 52 -->
    <ScalarVariable name="damping_drive" valueReference="213" causality="parameter" variability="fixed" initial="exact" description="viscous damping of the drive joint, on the rate spin_rate - swing_rate">
      <Real unit="N.m.s" start="0.0"/>
    </ScalarVariable>
    <!-- index 53 -->
    <ScalarVariable name="damping_steer" valueReference="214" causality="parameter" variability="fixed" initial="exact" description="viscous damping of the steer joint, on tilt_rate">
      <Real unit="N.m.s" start="0.0"/>
    </ScalarVariable>
    <!-- index 54 -->
    <ScalarVariable name="friction_coefficient" valueReference="215" causality="parameter" variability="fixed" initial="exact" description="Coulomb friction coefficient, used only for the slip check">
      <Real unit="1" start="1.0"/>
    </ScalarVariable>
    <!-- index 55 -->
    <ScalarVariable name="x0" valueReference="300" causality="parameter" variability="fixed" initial="exact" description="initial x of the shell centre">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <!-- index 56 -->
    <ScalarVariable name="y0" valueReference="301" causality="parameter" variability="fixed" initial="exact" description="initial y of the shell centre">
      <Real unit="m" start="0.0"/>
    </ScalarVariable>
    <!-- index 57 -->
    <ScalarVariable name="heading0" valueReference="302" causality="parameter" variability="fixed" initial="exact" description="initial heading">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <!-- index 58 -->
    <ScalarVariable name="lean0" valueReference="303" causality="parameter" variability="fixed" initial="exact" description="initial lean">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <!-- index 59 -->
    <ScalarVariable name="spin0" valueReference="304" causality="parameter" variability="fixed" initial="exact" description="initial spin of the shell about the axle">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <!-- index 60 -->
    <ScalarVariable name="swing0" valueReference="305" causality="parameter" variability="fixed" initial="exact" description="initial swing of the gimbal about the axle">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <!-- index 61 -->
    <ScalarVariable name="tilt0" valueReference="306" causality="parameter" variability="fixed" initial="exact" description="initial tilt of the pendulum relative to the gimbal">
      <Real unit="rad" start="0.0"/>
    </ScalarVariable>
    <!-- index 62 -->
    <ScalarVariable name="heading_rate0" valueReference="307" causality="parameter" variability="fixed" initial="exact" description="initial heading rate">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <!-- index 63 -->
    <ScalarVariable name="lean_rate0" valueReference="308" causality="parameter" variability="fixed" initial="exact" description="initial lean rate">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <!-- index 64 -->
    <ScalarVariable name="spin_rate0" valueReference="309" causality="parameter" variability="fixed" initial="exact" description="initial spin rate">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <!-- index 65 -->
    <ScalarVariable name="swing_rate0" valueReference="310" causality="parameter" variability="fixed" initial="exact" description="initial swing rate">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <!-- index 66 -->
    <ScalarVariable name="tilt_rate0" valueReference="311" causality="parameter" variability="fixed" initial="exact" description="initial tilt rate">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <!-- index 67 -->
    <ScalarVariable name="integrator" valueReference="403" causality="parameter" variability="fixed" initial="exact" description="integrator: 0 = dopri5 (adaptive Dormand-Prince 5(4), default), 1 = rk4 (fixed step max_step)">
      <Integer start="0" min="0" max="1"/>
    </ScalarVariable>
    <!-- index 68 -->
    <ScalarVariable name="rtol" valueReference="400" causality="parameter" variability="fixed" initial="exact" description="relative tolerance of dopri5; a tolerance given to fmi2SetupExperiment replaces it unless rtol was set">
      <Real unit="1" start="1e-10"/>
    </ScalarVariable>
    <!-- index 69 -->
    <ScalarVariable name="atol" valueReference="401" causality="parameter" variability="fixed" initial="exact" description="absolute tolerance of dopri5 (m, rad, rad/s alike)">
      <Real unit="1" start="1e-10"/>
    </ScalarVariable>
    <!-- index 70 -->
    <ScalarVariable name="max_step" valueReference="402" causality="parameter" variability="fixed" initial="exact" description="largest internal integrator step (the rk4 step), independent of the communication step; 0 = the integrator's default (rk4: 1 ms, dopri5: 50 ms)">
      <Real unit="s" start="0.0"/>
    </ScalarVariable>
    <!-- index 71 -->
    <ScalarVariable name="state_x" valueReference="500" causality="local" variability="continuous" description="x of the shell centre C">
      <Real unit="m" nominal="1.0"/>
    </ScalarVariable>
    <!-- index 72 -->
    <ScalarVariable name="state_y" valueReference="501" causality="local" variability="continuous" description="y of the shell centre C">
      <Real unit="m" nominal="1.0"/>
    </ScalarVariable>
    <!-- index 73 -->
    <ScalarVariable name="state_q_w" valueReference="502" causality="local" variability="continuous" description="shell orientation quaternion as integrated (not normalised), w">
      <Real unit="1" nominal="1.0"/>
    </ScalarVariable>
    <!-- index 74 -->
    <ScalarVariable name="state_q_x" valueReference="503" causality="local" variability="continuous" description="shell orientation quaternion as integrated, x">
      <Real unit="1" nominal="1.0"/>
    </ScalarVariable>
    <!-- index 75 -->
    <ScalarVariable name="state_q_y" valueReference="504" causality="local" variability="continuous" description="shell orientation quaternion as integrated, y">
      <Real unit="1" nominal="1.0"/>
    </ScalarVariable>
    <!-- index 76 -->
    <ScalarVariable name="state_q_z" valueReference="505" causality="local" variability="continuous" description="shell orientation quaternion as integrated, z">
      <Real unit="1" nominal="1.0"/>
    </ScalarVariable>
    <!-- index 77 -->
    <ScalarVariable name="state_drive_angle" valueReference="506" causality="local" variability="continuous" description="the shell relative to the gimbal about the axle">
      <Real unit="rad" nominal="1.0"/>
    </ScalarVariable>
    <!-- index 78 -->
    <ScalarVariable name="state_tilt" valueReference="507" causality="local" variability="continuous" description="pendulum tilt relative to the gimbal">
      <Real unit="rad" nominal="1.0"/>
    </ScalarVariable>
    <!-- index 79 -->
    <ScalarVariable name="state_shell_wx" valueReference="508" causality="local" variability="continuous" description="shell angular velocity, world x">
      <Real unit="rad/s" nominal="1.0"/>
    </ScalarVariable>
    <!-- index 80 -->
    <ScalarVariable name="state_shell_wy" valueReference="509" causality="local" variability="continuous" description="shell angular velocity, world y">
      <Real unit="rad/s" nominal="1.0"/>
    </ScalarVariable>
    <!-- index 81 -->
    <ScalarVariable name="state_shell_wz" valueReference="510" causality="local" variability="continuous" description="shell angular velocity, world z">
      <Real unit="rad/s" nominal="1.0"/>
    </ScalarVariable>
    <!-- index 82 -->
    <ScalarVariable name="state_drive_rate" valueReference="511" causality="local" variability="continuous" description="drive encoder rate">
      <Real unit="rad/s" nominal="1.0"/>
    </ScalarVariable>
    <!-- index 83 -->
    <ScalarVariable name="state_tilt_rate" valueReference="512" causality="local" variability="continuous" description="pendulum tilt rate">
      <Real unit="rad/s" nominal="1.0"/>
    </ScalarVariable>
    <!-- index 84 -->
    <ScalarVariable name="der(state_x)" valueReference="600" causality="local" variability="continuous" description="time derivative of the state">
      <Real unit="m/s" derivative="71"/>
    </ScalarVariable>
    <!-- index 85 -->
    <ScalarVariable name="der(state_y)" valueReference="601" causality="local" variability="continuous" description="time derivative of the state">
      <Real unit="m/s" derivative="72"/>
    </ScalarVariable>
    <!-- index 86 -->
    <ScalarVariable name="der(state_q_w)" valueReference="602" causality="local" variability="continuous" description="time derivative of the state">
      <Real unit="1/s" derivative="73"/>
    </ScalarVariable>
    <!-- index 87 -->
    <ScalarVariable name="der(state_q_x)" valueReference="603" causality="local" variability="continuous" description="time derivative of the state">
      <Real unit="1/s" derivative="74"/>
    </ScalarVariable>
    <!-- index 88 -->
    <ScalarVariable name="der(state_q_y)" valueReference="604" causality="local" variability="continuous" description="time derivative of the state">
      <Real unit="1/s" derivative="75"/>
    </ScalarVariable>
    <!-- index 89 -->
    <ScalarVariable name="der(state_q_z)" valueReference="605" causality="local" variability="continuous" description="time derivative of the state">
      <Real unit="1/s" derivative="76"/>
    </ScalarVariable>
    <!-- index 90 -->
    <ScalarVariable name="der(state_drive_angle)" valueReference="606" causality="local" variability="continuous" description="time derivative of the state">
      <Real unit="rad/s" derivative="77"/>
    </ScalarVariable>
    <!-- index 91 -->
    <ScalarVariable name="der(state_tilt)" valueReference="607" causality="local" variability="continuous" description="time derivative of the state">
      <Real unit="rad/s" derivative="78"/>
    </ScalarVariable>
    <!-- index 92 -->
    <ScalarVariable name="der(state_shell_wx)" valueReference="608" causality="local" variability="continuous" description="time derivative of the state">
      <Real unit="rad/s2" derivative="79"/>
    </ScalarVariable>
    <!-- index 93 -->
    <ScalarVariable name="der(state_shell_wy)" valueReference="609" causality="local" variability="continuous" description="time derivative of the state">
      <Real unit="rad/s2" derivative="80"/>
    </ScalarVariable>
    <!-- index 94 -->
    <ScalarVariable name="der(state_shell_wz)" valueReference="610" causality="local" variability="continuous" description="time derivative of the state">
      <Real unit="rad/s2" derivative="81"/>
    </ScalarVariable>
    <!-- index 95 -->
    <ScalarVariable name="der(state_drive_rate)" valueReference="611" causality="local" variability="continuous" description="time derivative of the state">
      <Real unit="rad/s2" derivative="82"/>
    </ScalarVariable>
    <!-- index 96 -->
    <ScalarVariable name="der(state_tilt_rate)" valueReference="612" causality="local" variability="continuous" description="time derivative of the state">
      <Real unit="rad/s2" derivative="83"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="3" dependencies="71"/>
      <Unknown index="4" dependencies="72"/>
      <Unknown index="5" dependencies="73 74 75 76"/>
      <Unknown index="6" dependencies="73 74 75 76"/>
      <Unknown index="7" dependencies="73 74 75 76"/>
      <Unknown index="8" dependencies="73 74 75 76 77"/>
      <Unknown index="9" dependencies="78"/>
      <Unknown index="10" dependencies="73 74 75 76 79 80 81"/>
      <Unknown index="11" dependencies="73 74 75 76 79 80"/>
      <Unknown index="12" dependencies="73 74 75 76 79 80 81"/>
      <Unknown index="13" dependencies="73 74 75 76 79 80 81 82"/>
      <Unknown index="14" dependencies="83"/>
      <Unknown index="15" dependencies="80"/>
      <Unknown index="16" dependencies="79"/>
      <Unknown index="17" dependencies="73 74 75 76"/>
      <Unknown index="18" dependencies="73 74 75 76"/>
      <Unknown index="19" dependencies="73 74 75 76"/>
      <Unknown index="20" dependencies="73 74 75 76"/>
      <Unknown index="21" dependencies="71 73 74 75 76 77 78"/>
      <Unknown index="22" dependencies="72 73 74 75 76 77 78"/>
      <Unknown index="23" dependencies="73 74 75 76 77 78"/>
      <Unknown index="24" dependencies="73 74 75 76 77 78 79 80 81 82 83"/>
      <Unknown index="25" dependencies="1 2 73 74 75 76 77 78 79 80 81 82 83"/>
      <Unknown index="26" dependencies="1 2 73 74 75 76 77 78 79 80 81 82 83"/>
      <Unknown index="27" dependencies="1 2 73 74 75 76 77 78 79 80 81 82 83"/>
      <Unknown index="28" dependencies="77"/>
      <Unknown index="29" dependencies="82"/>
      <Unknown index="30" dependencies="79"/>
      <Unknown index="31" dependencies="80"/>
      <Unknown index="32" dependencies="81"/>
      <Unknown index="33" dependencies="73 74 75 76 77 79 80 81"/>
      <Unknown index="34" dependencies="73 74 75 76 79 80 81 82"/>
      <Unknown index="35" dependencies="73 74 75 76 77 79 80 81"/>
      <Unknown index="36" dependencies="1 2 73 74 75 76 77 78 79 80 81 82 83"/>
      <Unknown index="37" dependencies="1 2 73 74 75 76 77 78 79 80 81 82 83"/>
      <Unknown index="38" dependencies="1 2 73 74 75 76 77 78 79 80 81 82 83"/>
    </Outputs>
    <Derivatives>
      <Unknown index="84" dependencies="80"/>
      <Unknown index="85" dependencies="79"/>
      <Unknown index="86" dependencies="74 75 76 79 80 81"/>
      <Unknown index="87" dependencies="73 75 76 79 80 81"/>
      <Unknown index="88" dependencies="73 74 76 79 80 81"/>
      <Unknown index="89" dependencies="73 74 75 79 80 81"/>
      <Unknown index="90" dependencies="82"/>
      <Unknown index="91" dependencies="83"/>
      <Unknown index="92" dependencies="1 2 73 74 75 76 77 78 79 80 81 82 83"/>
      <Unknown index="93" dependencies="1 2 73 74 75 76 77 78 79 80 81 82 83"/>
      <Unknown index="94" dependencies="1 2 73 74 75 76 77 78 79 80 81 82 83"/>
      <Unknown index="95" dependencies="1 2 73 74 75 76 77 78 79 80 81 82 83"/>
      <Unknown index="96" dependencies="1 2 73 74 75 76 77 78 79 80 81 82 83"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="3" dependencies="55"/>
      <Unknown index="4" dependencies="56"/>
      <Unknown index="5" dependencies="57"/>
      <Unknown index="6" dependencies="58"/>
      <Unknown index="7" dependencies="59"/>
      <Unknown index="8" dependencies="60"/>
      <Unknown index="9" dependencies="61"/>
      <Unknown index="10" dependencies="62"/>
      <Unknown index="11" dependencies="63"/>
      <Unknown index="12" dependencies="64"/>
      <Unknown index="13" dependencies="65"/>
      <Unknown index="14" dependencies="66"/>
      <Unknown index="15" dependencies="39 57 58 63 64"/>
      <Unknown index="16" dependencies="39 57 58 63 64"/>
      <Unknown index="17" dependencies="57 58 59"/>
      <Unknown index="18" dependencies="57 58 59"/>
      <Unknown index="19" dependencies="57 58 59"/>
      <Unknown index="20" dependencies="57 58 59"/>
      <Unknown index="21" dependencies="40 55 57 58 60 61"/>
      <Unknown index="22" dependencies="40 56 57 58 60 61"/>
      <Unknown index="23" dependencies="39 40 58 60 61"/>
      <Unknown index="24" dependencies="39 40 41 42 43 44 45 46 47 48 49 50 51 58 60 61 62 63 64 65 66"/>
      <Unknown index="25" dependencies="1 2 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 57 58 60 61 62 63 64 65 66"/>
      <Unknown index="26" dependencies="1 2 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 57 58 60 61 62 63 64 65 66"/>
      <Unknown index="27" dependencies="1 2 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 58 60 61 62 63 64 65 66"/>
      <Unknown index="28" dependencies="59 60"/>
      <Unknown index="29" dependencies="64 65"/>
      <Unknown index="30" dependencies="57 58 63 64"/>
      <Unknown index="31" dependencies="57 58 63 64"/>
      <Unknown index="32" dependencies="58 62 64"/>
      <Unknown index="33" dependencies="58 60 62 63"/>
      <Unknown index="34" dependencies="58 62 65"/>
      <Unknown index="35" dependencies="58 60 62 63"/>
      <Unknown index="36" dependencies="1 2 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 58 60 61 62 63 64 65 66"/>
      <Unknown index="37" dependencies="1 2 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 58 60 61 62 63 64 65 66"/>
      <Unknown index="38" dependencies="1 2 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 58 60 61 62 63 64 65 66"/>
      <Unknown index="71" dependencies="55"/>
      <Unknown index="72" dependencies="56"/>
      <Unknown index="73" dependencies="57 58 59"/>
      <Unknown index="74" dependencies="57 58 59"/>
      <Unknown index="75" dependencies="57 58 59"/>
      <Unknown index="76" dependencies="57 58 59"/>
      <Unknown index="77" dependencies="59 60"/>
      <Unknown index="78" dependencies="61"/>
      <Unknown index="79" dependencies="57 58 63 64"/>
      <Unknown index="80" dependencies="57 58 63 64"/>
      <Unknown index="81" dependencies="58 62 64"/>
      <Unknown index="82" dependencies="64 65"/>
      <Unknown index="83" dependencies="66"/>
      <Unknown index="84" dependencies="39 57 58 63 64"/>
      <Unknown index="85" dependencies="39 57 58 63 64"/>
      <Unknown index="86" dependencies="57 58 59 62 63 64"/>
      <Unknown index="87" dependencies="57 58 59 62 63 64"/>
      <Unknown index="88" dependencies="57 58 59 62 63 64"/>
      <Unknown index="89" dependencies="57 58 59 62 63 64"/>
      <Unknown index="90" dependencies="64 65"/>
      <Unknown index="91" dependencies="66"/>
      <Unknown index="92" dependencies="1 2 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 57 58 60 61 62 63 64 65 66"/>
      <Unknown index="93" dependencies="1 2 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 57 58 60 61 62 63 64 65 66"/>
      <Unknown index="94" dependencies="1 2 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 58 60 61 62 63 64 65 66"/>
      <Unknown index="95" dependencies="1 2 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 58 60 61 62 63 64 65 66"/>
      <Unknown index="96" dependencies="1 2 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 58 60 61 62 63 64 65 66"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
