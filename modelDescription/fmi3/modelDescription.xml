<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="SphericalRobot"
  instantiationToken="{f435eb49-624e-6cc3-81a9-5bae6d16a672}"
  description="Pendulum-driven spherical robot: exact nonholonomic dynamics (spherebot plant)"
  generationTool="spherebot xtask 0.1.0"
  variableNamingConvention="flat">
  <ModelExchange
    modelIdentifier="SphericalRobot"
    needsExecutionTool="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUState="true"
    canSerializeFMUState="true"
    providesDirectionalDerivatives="true"
    providesAdjointDerivatives="true"
    providesPerElementDependencies="false"
    needsCompletedIntegratorStep="true"
    providesEvaluateDiscreteStates="false"/>
  <CoSimulation
    modelIdentifier="SphericalRobot"
    needsExecutionTool="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canGetAndSetFMUState="true"
    canSerializeFMUState="true"
    providesDirectionalDerivatives="true"
    providesAdjointDerivatives="true"
    providesPerElementDependencies="false"
    canHandleVariableCommunicationStepSize="true"
    maxOutputDerivativeOrder="0"
    providesIntermediateUpdate="false"
    mightReturnEarlyFromDoStep="false"
    canReturnEarlyAfterIntermediateUpdate="false"
    hasEventMode="false"
    providesEvaluateDiscreteStates="false"/>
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
    <Float64 name="time" valueReference="900" causality="independent" variability="continuous" unit="s" description="simulation time"/>
    <Float64 name="tau_drive" valueReference="0" causality="input" variability="continuous" description="drive torque, N.m (paper tau_alpha): +tau on the shell, -tau on the gimbal, about the axle" unit="N.m" start="0.0"/>
    <Float64 name="tau_steer" valueReference="1" causality="input" variability="continuous" description="steer torque, N.m (paper tau_beta): +tau on the pendulum, -tau on the gimbal, about the gimbal's x axis" unit="N.m" start="0.0"/>
    <Float64 name="x" valueReference="100" causality="output" variability="continuous" description="x of the shell centre C (paper X_c)" unit="m"/>
    <Float64 name="y" valueReference="101" causality="output" variability="continuous" description="y of the shell centre C (paper Y_c)" unit="m"/>
    <Float64 name="heading" valueReference="102" causality="output" variability="continuous" description="heading (paper phi)" unit="rad"/>
    <Float64 name="lean" valueReference="103" causality="output" variability="continuous" description="lean (paper u)" unit="rad"/>
    <Float64 name="spin" valueReference="104" causality="output" variability="continuous" description="shell spin about the axle (paper v)" unit="rad"/>
    <Float64 name="swing" valueReference="105" causality="output" variability="continuous" description="gimbal swing about the axle, from B (paper alpha)" unit="rad"/>
    <Float64 name="tilt" valueReference="106" causality="output" variability="continuous" description="pendulum tilt relative to the gimbal (paper beta)" unit="rad"/>
    <Float64 name="heading_rate" valueReference="107" causality="output" variability="continuous" description="heading rate" unit="rad/s"/>
    <Float64 name="lean_rate" valueReference="108" causality="output" variability="continuous" description="lean rate" unit="rad/s"/>
    <Float64 name="spin_rate" valueReference="109" causality="output" variability="continuous" description="spin rate" unit="rad/s"/>
    <Float64 name="swing_rate" valueReference="110" causality="output" variability="continuous" description="swing rate" unit="rad/s"/>
    <Float64 name="tilt_rate" valueReference="111" causality="output" variability="continuous" description="tilt rate" unit="rad/s"/>
    <Float64 name="vx" valueReference="112" causality="output" variability="continuous" description="x velocity of the shell centre" unit="m/s"/>
    <Float64 name="vy" valueReference="113" causality="output" variability="continuous" description="y velocity of the shell centre" unit="m/s"/>
    <Float64 name="q_w" valueReference="114" causality="output" variability="continuous" description="shell orientation quaternion Rz(heading)Rx(lean)Ry(spin), w" unit="1"/>
    <Float64 name="q_x" valueReference="115" causality="output" variability="continuous" description="shell orientation quaternion, x" unit="1"/>
    <Float64 name="q_y" valueReference="116" causality="output" variability="continuous" description="shell orientation quaternion, y" unit="1"/>
    <Float64 name="q_z" valueReference="117" causality="output" variability="continuous" description="shell orientation quaternion, z" unit="1"/>
    <Float64 name="pendulum_x" valueReference="118" causality="output" variability="continuous" description="x of the pendulum's centre of mass" unit="m"/>
    <Float64 name="pendulum_y" valueReference="119" causality="output" variability="continuous" description="y of the pendulum's centre of mass" unit="m"/>
    <Float64 name="pendulum_z" valueReference="120" causality="output" variability="continuous" description="height of the pendulum's centre of mass" unit="m"/>
    <Float64 name="energy" valueReference="121" causality="output" variability="continuous" description="total energy T + P (zero at rest with the pendulum at the height of C)" unit="J"/>
    <Float64 name="contact_fx" valueReference="122" causality="output" variability="continuous" description="ground force on the shell, x" unit="N"/>
    <Float64 name="contact_fy" valueReference="123" causality="output" variability="continuous" description="ground force on the shell, y" unit="N"/>
    <Float64 name="contact_fz" valueReference="124" causality="output" variability="continuous" description="ground force on the shell, z (normal force)" unit="N"/>
    <Float64 name="drive_angle" valueReference="125" causality="output" variability="continuous" description="drive encoder: the shell relative to the gimbal about the axle" unit="rad"/>
    <Float64 name="drive_rate" valueReference="126" causality="output" variability="continuous" description="drive encoder rate" unit="rad/s"/>
    <Float64 name="shell_wx" valueReference="127" causality="output" variability="continuous" description="shell angular velocity, world x" unit="rad/s"/>
    <Float64 name="shell_wy" valueReference="128" causality="output" variability="continuous" description="shell angular velocity, world y" unit="rad/s"/>
    <Float64 name="shell_wz" valueReference="129" causality="output" variability="continuous" description="shell angular velocity, world z" unit="rad/s"/>
    <Float64 name="imu_wx" valueReference="130" causality="output" variability="continuous" description="gyroscope on the gimbal: gimbal angular velocity, gimbal x" unit="rad/s"/>
    <Float64 name="imu_wy" valueReference="131" causality="output" variability="continuous" description="gyroscope on the gimbal: gimbal angular velocity, gimbal y (the axle)" unit="rad/s"/>
    <Float64 name="imu_wz" valueReference="132" causality="output" variability="continuous" description="gyroscope on the gimbal: gimbal angular velocity, gimbal z" unit="rad/s"/>
    <Float64 name="imu_ax" valueReference="133" causality="output" variability="continuous" description="accelerometer on the gimbal at C: specific force, gimbal x" unit="m/s2"/>
    <Float64 name="imu_ay" valueReference="134" causality="output" variability="continuous" description="accelerometer on the gimbal at C: specific force, gimbal y" unit="m/s2"/>
    <Float64 name="imu_az" valueReference="135" causality="output" variability="continuous" description="accelerometer on the gimbal at C: specific force, gimbal z" unit="m/s2"/>
    <Float64 name="R" valueReference="200" causality="parameter" variability="fixed" initial="exact" description="shell radius (paper R)" unit="m" start="0.3"/>
    <Float64 name="l" valueReference="201" causality="parameter" variability="fixed" initial="exact" description="distance from the shell centre to the pendulum's centre of mass (paper l)" unit="m" start="0.15"/>
    <Float64 name="m_shell" valueReference="202" causality="parameter" variability="fixed" initial="exact" description="shell mass" unit="kg" start="8.333333333333334"/>
    <Float64 name="m_gimbal" valueReference="203" causality="parameter" variability="fixed" initial="exact" description="gimbal mass (centre of mass at the shell centre)" unit="kg" start="10.666666666666666"/>
    <Float64 name="m_pendulum" valueReference="204" causality="parameter" variability="fixed" initial="exact" description="pendulum (counter-weight) mass" unit="kg" start="6.0"/>
    <Float64 name="I_shell" valueReference="205" causality="parameter" variability="fixed" initial="exact" description="shell central moment of inertia, isotropic (paper I_s)" unit="kg.m2" start="0.3"/>
    <Float64 name="I_gimbal_x" valueReference="206" causality="parameter" variability="fixed" initial="exact" description="gimbal central inertia about its x axis" unit="kg.m2" start="0.1"/>
    <Float64 name="I_gimbal_y" valueReference="207" causality="parameter" variability="fixed" initial="exact" description="gimbal central inertia about its y axis (the axle)" unit="kg.m2" start="0.1"/>
    <Float64 name="I_gimbal_z" valueReference="208" causality="parameter" variability="fixed" initial="exact" description="gimbal central inertia about its z axis" unit="kg.m2" start="0.1"/>
    <Float64 name="I_pendulum_x" valueReference="209" causality="parameter" variability="fixed" initial="exact" description="pendulum inertia about its centre of mass, x axis (the tilt axis)" unit="kg.m2" start="0.1"/>
    <Float64 name="I_pendulum_y" valueReference="210" causality="parameter" variability="fixed" initial="exact" description="pendulum inertia about its centre of mass, y axis" unit="kg.m2" start="0.1"/>
    <Float64 name="I_pendulum_z" valueReference="211" causality="parameter" variability="fixed" initial="exact" description="pendulum inertia about its centre of mass, z axis (along the rod)" unit="kg.m2" start="0.1"/>
    <Float64 name="g" valueReference="212" causality="parameter" variability="fixed" initial="exact" description="gravitational acceleration" unit="m/s2" start="9.81"/>
    <Float64 name="damping_drive" valueReference="213" causality="parameter" variability="fixed" initial="exact" description="viscous damping of the drive joint, on the rate spin_rate - swing_rate" unit="N.m.s" start="0.0"/>
    <Float64 name="damping_steer" valueReference="214" causality="parameter" variability="fixed" initial="exact" description="viscous damping of the steer joint, on tilt_rate" unit="N.m.s" start="0.0"/>
    <Float64 name="friction_coefficient" valueReference="215" causality="parameter" variability="fixed" initial="exact" description="Coulomb friction coefficient, used only for the slip check" unit="1" start="1.0"/>
    <Float64 name="x0" valueReference="300" causality="parameter" variability="fixed" initial="exact" description="initial x of the shell centre" unit="m" start="0.0"/>
    <Float64 name="y0" valueReference="301" causality="parameter" variability="fixed" initial="exact" description="initial y of the shell centre" unit="m" start="0.0"/>
    <Float64 name="heading0" valueReference="302" causality="parameter" variability="fixed" initial="exact" description="initial heading" unit="rad" start="0.0"/>
    <Float64 name="lean0" valueReference="303" causality="parameter" variability="fixed" initial="exact" description="initial lean" unit="rad" start="0.0"/>
    <Float64 name="spin0" valueReference="304" causality="parameter" variability="fixed" initial="exact" description="initial spin of the shell about the axle" unit="rad" start="0.0"/>
    <Float64 name="swing0" valueReference="305" causality="parameter" variability="fixed" initial="exact" description="initial swing of the gimbal about the axle" unit="rad" start="0.0"/>
    <Float64 name="tilt0" valueReference="306" causality="parameter" variability="fixed" initial="exact" description="initial tilt of the pendulum relative to the gimbal" unit="rad" start="0.0"/>
    <Float64 name="heading_rate0" valueReference="307" causality="parameter" variability="fixed" initial="exact" description="initial heading rate" unit="rad/s" start="0.0"/>
    <Float64 name="lean_rate0" valueReference="308" causality="parameter" variability="fixed" initial="exact" description="initial lean rate" unit="rad/s" start="0.0"/>
    <Float64 name="spin_rate0" valueReference="309" causality="parameter" variability="fixed" initial="exact" description="initial spin rate" unit="rad/s" start="0.0"/>
    <Float64 name="swing_rate0" valueReference="310" causality="parameter" variability="fixed" initial="exact" description="initial swing rate" unit="rad/s" start="0.0"/>
    <Float64 name="tilt_rate0" valueReference="311" causality="parameter" variability="fixed" initial="exact" description="initial tilt rate" unit="rad/s" start="0.0"/>
    <Int32 name="integrator" valueReference="403" causality="parameter" variability="fixed" initial="exact" description="integrator: 0 = dopri5 (adaptive Dormand-Prince 5(4), default), 1 = rk4 (fixed step max_step)" min="0" max="1" start="0"/>
    <Float64 name="rtol" valueReference="400" causality="parameter" variability="fixed" initial="exact" description="relative tolerance of dopri5; a tolerance given to fmi3EnterInitializationMode replaces it unless rtol was set" unit="1" start="1e-10"/>
    <Float64 name="atol" valueReference="401" causality="parameter" variability="fixed" initial="exact" description="absolute tolerance of dopri5 (m, rad, rad/s alike)" unit="1" start="1e-10"/>
    <Float64 name="max_step" valueReference="402" causality="parameter" variability="fixed" initial="exact" description="largest internal integrator step (the rk4 step), independent of the communication step; 0 = the integrator's default (rk4: 1 ms, dopri5: 50 ms)" unit="s" start="0.0"/>
    <Float64 name="state_x" valueReference="500" causality="local" variability="continuous" description="x of the shell centre C" unit="m" nominal="1.0"/>
    <Float64 name="state_y" valueReference="501" causality="local" variability="continuous" description="y of the shell centre C" unit="m" nominal="1.0"/>
    <Float64 name="state_q_w" valueReference="502" causality="local" variability="continuous" description="shell orientation quaternion as integrated (not normalised), w" unit="1" nominal="1.0"/>
    <Float64 name="state_q_x" valueReference="503" causality="local" variability="continuous" description="shell orientation quaternion as integrated, x" unit="1" nominal="1.0"/>
    <Float64 name="state_q_y" valueReference="504" causality="local" variability="continuous" description="shell orientation quaternion as integrated, y" unit="1" nominal="1.0"/>
    <Float64 name="state_q_z" valueReference="505" causality="local" variability="continuous" description="shell orientation quaternion as integrated, z" unit="1" nominal="1.0"/>
    <Float64 name="state_drive_angle" valueReference="506" causality="local" variability="continuous" description="the shell relative to the gimbal about the axle" unit="rad" nominal="1.0"/>
    <Float64 name="state_tilt" valueReference="507" causality="local" variability="continuous" description="pendulum tilt relative to the gimbal" unit="rad" nominal="1.0"/>
    <Float64 name="state_shell_wx" valueReference="508" causality="local" variability="continuous" description="shell angular velocity, world x" unit="rad/s" nominal="1.0"/>
    <Float64 name="state_shell_wy" valueReference="509" causality="local" variability="continuous" description="shell angular velocity, world y" unit="rad/s" nominal="1.0"/>
    <Float64 name="state_shell_wz" valueReference="510" causality="local" variability="continuous" description="shell angular velocity, world z" unit="rad/s" nominal="1.0"/>
    <Float64 name="state_drive_rate" valueReference="511" causality="local" variability="continuous" description="drive encoder rate" unit="rad/s" nominal="1.0"/>
    <Float64 name="state_tilt_rate" valueReference="512" causality="local" variability="continuous" description="pendulum tilt rate" unit="rad/s" nominal="1.0"/>
    <Float64 name="der(state_x)" valueReference="600" causality="local" variability="continuous" description="time derivative of the state" unit="m/s" derivative="500"/>
    <Float64 name="der(state_y)" valueReference="601" causality="local" variability="continuous" description="time derivative of the state" unit="m/s" derivative="501"/>
    <Float64 name="der(state_q_w)" valueReference="602" causality="local" variability="continuous" description="time derivative of the state" unit="1/s" derivative="502"/>
    <Float64 name="der(state_q_x)" valueReference="603" causality="local" variability="continuous" description="time derivative of the state" unit="1/s" derivative="503"/>
    <Float64 name="der(state_q_y)" valueReference="604" causality="local" variability="continuous" description="time derivative of the state" unit="1/s" derivative="504"/>
    <Float64 name="der(state_q_z)" valueReference="605" causality="local" variability="continuous" description="time derivative of the state" unit="1/s" derivative="505"/>
    <Float64 name="der(state_drive_angle)" valueReference="606" causality="local" variability="continuous" description="time derivative of the state" unit="rad/s" derivative="506"/>
    <Float64 name="der(state_tilt)" valueReference="607" causality="local" variability="continuous" description="time derivative of the state" unit="rad/s" derivative="507"/>
    <Float64 name="der(state_shell_wx)" valueReference="608" causality="local" variability="continuous" description="time derivative of the state" unit="rad/s2" derivative="508"/>
    <Float64 name="der(state_shell_wy)" valueReference="609" causality="local" variability="continuous" description="time derivative of the state" unit="rad/s2" derivative="509"/>
    <Float64 name="der(state_shell_wz)" valueReference="610" causality="local" variability="continuous" description="time derivative of the state" unit="rad/s2" derivative="510"/>
    <Float64 name="der(state_drive_rate)" valueReference="611" causality="local" variability="continuous" description="time derivative of the state" unit="rad/s2" derivative="511"/>
    <Float64 name="der(state_tilt_rate)" valueReference="612" causality="local" variability="continuous" description="time derivative of the state" unit="rad/s2" derivative="512"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="100" dependencies="500"/>
    <Output valueReference="101" dependencies="501"/>
    <Output valueReference="102" dependencies="502 503 504 505"/>
    <Output valueReference="103" dependencies="502 503 504 505"/>
    <Output valueReference="104" dependencies="502 503 504 505"/>
    <Output valueReference="105" dependencies="502 503 504 505 506"/>
    <Output valueReference="106" dependencies="507"/>
    <Output valueReference="107" dependencies="502 503 504 505 508 509 510"/>
    <Output valueReference="108" dependencies="502 503 504 505 508 509"/>
    <Output valueReference="109" dependencies="502 503 504 505 508 509 510"/>
    <Output valueReference="110" dependencies="502 503 504 505 508 509 510 511"/>
    <Output valueReference="111" dependencies="512"/>
    <Output valueReference="112" dependencies="509"/>
    <Output valueReference="113" dependencies="508"/>
    <Output valueReference="114" dependencies="502 503 504 505"/>
    <Output valueReference="115" dependencies="502 503 504 505"/>
    <Output valueReference="116" dependencies="502 503 504 505"/>
    <Output valueReference="117" dependencies="502 503 504 505"/>
    <Output valueReference="118" dependencies="500 502 503 504 505 506 507"/>
    <Output valueReference="119" dependencies="501 502 503 504 505 506 507"/>
    <Output valueReference="120" dependencies="502 503 504 505 506 507"/>
    <Output valueReference="121" dependencies="502 503 504 505 506 507 508 509 510 511 512"/>
    <Output valueReference="122" dependencies="0 1 502 503 504 505 506 507 508 509 510 511 512"/>
    <Output valueReference="123" dependencies="0 1 502 503 504 505 506 507 508 509 510 511 512"/>
    <Output valueReference="124" dependencies="0 1 502 503 504 505 506 507 508 509 510 511 512"/>
    <Output valueReference="125" dependencies="506"/>
    <Output valueReference="126" dependencies="511"/>
    <Output valueReference="127" dependencies="508"/>
    <Output valueReference="128" dependencies="509"/>
    <Output valueReference="129" dependencies="510"/>
    <Output valueReference="130" dependencies="502 503 504 505 506 508 509 510"/>
    <Output valueReference="131" dependencies="502 503 504 505 508 509 510 511"/>
    <Output valueReference="132" dependencies="502 503 504 505 506 508 509 510"/>
    <Output valueReference="133" dependencies="0 1 502 503 504 505 506 507 508 509 510 511 512"/>
    <Output valueReference="134" dependencies="0 1 502 503 504 505 506 507 508 509 510 511 512"/>
    <Output valueReference="135" dependencies="0 1 502 503 504 505 506 507 508 509 510 511 512"/>
    <ContinuousStateDerivative valueReference="600" dependencies="509"/>
    <ContinuousStateDerivative valueReference="601" dependencies="508"/>
    <ContinuousStateDerivative valueReference="602" dependencies="503 504 505 508 509 510"/>
    <ContinuousStateDerivative valueReference="603" dependencies="502 504 505 508 509 510"/>
    <ContinuousStateDerivative valueReference="604" dependencies="502 503 505 508 509 510"/>
    <ContinuousStateDerivative valueReference="605" dependencies="502 503 504 508 509 510"/>
    <ContinuousStateDerivative valueReference="606" dependencies="511"/>
    <ContinuousStateDerivative valueReference="607" dependencies="512"/>
    <ContinuousStateDerivative valueReference="608" dependencies="0 1 502 503 504 505 506 507 508 509 510 511 512"/>
    <ContinuousStateDerivative valueReference="609" dependencies="0 1 502 503 504 505 506 507 508 509 510 511 512"/>
    <ContinuousStateDerivative valueReference="610" dependencies="0 1 502 503 504 505 506 507 508 509 510 511 512"/>
    <ContinuousStateDerivative valueReference="611" dependencies="0 1 502 503 504 505 506 507 508 509 510 511 512"/>
    <ContinuousStateDerivative valueReference="612" dependencies="0 1 502 503 504 505 506 507 508 509 510 511 512"/>
    <InitialUnknown valueReference="100" dependencies="300"/>
    <InitialUnknown valueReference="101" dependencies="301"/>
    <InitialUnknown valueReference="102" dependencies="302"/>
    <InitialUnknown valueReference="103" dependencies="303"/>
    <InitialUnknown valueReference="104" dependencies="304"/>
    <InitialUnknown valueReference="105" dependencies="305"/>
    <InitialUnknown valueReference="106" dependencies="306"/>
    <InitialUnknown valueReference="107" dependencies="307"/>
    <InitialUnknown valueReference="108" dependencies="308"/>
    <InitialUnknown valueReference="109" dependencies="309"/>
    <InitialUnknown valueReference="110" dependencies="310"/>
    <InitialUnknown valueReference="111" dependencies="311"/>
    <InitialUnknown valueReference="112" dependencies="200 302 303 308 309"/>
    <InitialUnknown valueReference="113" dependencies="200 302 303 308 309"/>
    <InitialUnknown valueReference="114" dependencies="302 303 304"/>
    <InitialUnknown valueReference="115" dependencies="302 303 304"/>
    <InitialUnknown valueReference="116" dependencies="302 303 304"/>
    <InitialUnknown valueReference="117" dependencies="302 303 304"/>
    <InitialUnknown valueReference="118" dependencies="201 300 302 303 305 306"/>
    <InitialUnknown valueReference="119" dependencies="201 301 302 303 305 306"/>
    <InitialUnknown valueReference="120" dependencies="200 201 303 305 306"/>
    <InitialUnknown valueReference="121" dependencies="200 201 202 203 204 205 206 207 208 209 210 211 212 303 305 306 307 308 309 310 311"/>
    <InitialUnknown valueReference="122" dependencies="0 1 200 201 202 203 204 205 206 207 208 209 210 211 212 213 214 302 303 305 306 307 308 309 310 311"/>
    <InitialUnknown valueReference="123" dependencies="0 1 200 201 202 203 204 205 206 207 208 209 210 211 212 213 214 302 303 305 306 307 308 309 310 311"/>
    <InitialUnknown valueReference="124" dependencies="0 1 200 201 202 203 204 205 206 207 208 209 210 211 212 213 214 303 305 306 307 308 309 310 311"/>
    <InitialUnknown valueReference="125" dependencies="304 305"/>
    <InitialUnknown valueReference="126" dependencies="309 310"/>
    <InitialUnknown valueReference="127" dependencies="302 303 308 309"/>
    <InitialUnknown valueReference="128" dependencies="302 303 308 309"/>
    <InitialUnknown valueReference="129" dependencies="303 307 309"/>
    <InitialUnknown valueReference="130" dependencies="303 305 307 308"/>
    <InitialUnknown valueReference="131" dependencies="303 307 310"/>
    <InitialUnknown valueReference="132" dependencies="303 305 307 308"/>
    <InitialUnknown valueReference="133" dependencies="0 1 200 201 202 203 204 205 206 207 208 209 210 211 212 213 214 303 305 306 307 308 309 310 311"/>
    <InitialUnknown valueReference="134" dependencies="0 1 200 201 202 203 204 205 206 207 208 209 210 211 212 213 214 303 305 306 307 308 309 310 311"/>
    <InitialUnknown valueReference="135" dependencies="0 1 200 201 202 203 204 205 206 207 208 209 210 211 212 213 214 303 305 306 307 308 309 310 311"/>
    <InitialUnknown valueReference="500" dependencies="300"/>
    <InitialUnknown valueReference="501" dependencies="301"/>
    <InitialUnknown valueReference="502" dependencies="302 303 304"/>
    <InitialUnknown valueReference="503" dependencies="302 303 304"/>
    <InitialUnknown valueReference="504" dependencies="302 303 304"/>
    <InitialUnknown valueReference="505" dependencies="302 303 304"/>
    <InitialUnknown valueReference="506" dependencies="304 305"/>
    <InitialUnknown valueReference="507" dependencies="306"/>
    <InitialUnknown valueReference="508" dependencies="302 303 308 309"/>
    <InitialUnknown valueReference="509" dependencies="302 303 308 309"/>
    <InitialUnknown valueReference="510" dependencies="303 307 309"/>
    <InitialUnknown valueReference="511" dependencies="309 310"/>
    <InitialUnknown valueReference="512" dependencies="311"/>
    <InitialUnknown valueReference="600" dependencies="200 302 303 308 309"/>
    <InitialUnknown valueReference="601" dependencies="200 302 303 308 309"/>
    <InitialUnknown valueReference="602" dependencies="302 303 304 307 308 309"/>
    <InitialUnknown valueReference="603" dependencies="302 303 304 307 308 309"/>
    <InitialUnknown valueReference="604" dependencies="302 303 304 307 308 309"/>
    <InitialUnknown valueReference="605" dependencies="302 303 304 307 308 309"/>
    <InitialUnknown valueReference="606" dependencies="309 310"/>
    <InitialUnknown valueReference="607" dependencies="311"/>
    <InitialUnknown valueReference="608" dependencies="0 1 200 201 202 203 204 205 206 207 208 209 210 211 212 213 214 302 303 305 306 307 308 309 310 311"/>
    <InitialUnknown valueReference="609" dependencies="0 1 200 201 202 203 204 205 206 207 208 209 210 211 212 213 214 302 303 305 306 307 308 309 310 311"/>
    <InitialUnknown valueReference="610" dependencies="0 1 200 201 202 203 204 205 206 207 208 209 210 211 212 213 214 303 305 306 307 308 309 310 311"/>
    <InitialUnknown valueReference="611" dependencies="0 1 200 201 202 203 204 205 206 207 208 209 210 211 212 213 214 303 305 306 307 308 309 310 311"/>
    <InitialUnknown valueReference="612" dependencies="0 1 200 201 202 203 204 205 206 207 208 209 210 211 212 213 214 303 305 306 307 308 309 310 311"/>
  </ModelStructure>
</fmiModelDescription>
