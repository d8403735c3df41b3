<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Spacecraft" guid="@GUID@"
  description="Rigid spacecraft with three voltage-driven reaction wheels, gyro, tachometers and star tracker"
  generationTool="spacecraft-hil @VERSION@" generationDateAndTime="@DATE@" version="@VERSION@" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Spacecraft" canHandleVariableCommunicationStepSize="true" canNotUseMemoryManagementFunctions="false">
    <SourceFiles>
      <File name="model.c"/>
      <File name="sensors.c"/>
      <File name="glue.c"/>
      <File name="lifecycle.c"/>
      <File name="fmi2.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="A"><BaseUnit A="1"/></Unit>
    <Unit name="Hz"><BaseUnit s="-1"/></Unit>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m.s"><BaseUnit kg="1" m="2" s="-1"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="N.m/A"><BaseUnit kg="1" m="2" s="-2" A="-1"/></Unit>
    <Unit name="Ohm"><BaseUnit kg="1" m="2" s="-3" A="-2"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
    <Unit name="arcsec"><BaseUnit rad="1" factor="4.84813681109536e-06"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="deg/s" factor="57.29577951308232"/>
      <DisplayUnit name="rpm" factor="9.549296585513721"/>
    </Unit>
    <Unit name="rad/s/sqrt(Hz)"/>
    <Unit name="rad/s/sqrt(s)"/>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="refused calls and bad values: the call, the variable, the reason"/>
    <Category name="logAll" description="everything else (with debug logging on)"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="100" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="V[1]" valueReference="1" causality="input" variability="continuous" description="wheel motor voltage command"><Real unit="V" start="0.0"/></ScalarVariable>
    <ScalarVariable name="V[2]" valueReference="2" causality="input" variability="continuous" description="wheel motor voltage command"><Real unit="V" start="0.0"/></ScalarVariable>
    <ScalarVariable name="V[3]" valueReference="3" causality="input" variability="continuous" description="wheel motor voltage command"><Real unit="V" start="0.0"/></ScalarVariable>
    <ScalarVariable name="T_ext[1]" valueReference="4" causality="input" variability="continuous" description="external torque, body axes"><Real unit="N.m" start="0.0"/></ScalarVariable>
    <ScalarVariable name="T_ext[2]" valueReference="5" causality="input" variability="continuous" description="external torque, body axes"><Real unit="N.m" start="0.0"/></ScalarVariable>
    <ScalarVariable name="T_ext[3]" valueReference="6" causality="input" variability="continuous" description="external torque, body axes"><Real unit="N.m" start="0.0"/></ScalarVariable>
    <ScalarVariable name="beta0_init" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="initial attitude quaternion, scalar part"><Real unit="1" start="1.0"/></ScalarVariable>
    <ScalarVariable name="beta_init[1]" valueReference="11" causality="parameter" variability="fixed" initial="exact" description="initial attitude quaternion, vector part"><Real unit="1" start="0.0"/></ScalarVariable>
    <ScalarVariable name="beta_init[2]" valueReference="12" causality="parameter" variability="fixed" initial="exact" description="initial attitude quaternion, vector part"><Real unit="1" start="0.0"/></ScalarVariable>
    <ScalarVariable name="beta_init[3]" valueReference="13" causality="parameter" variability="fixed" initial="exact" description="initial attitude quaternion, vector part"><Real unit="1" start="0.0"/></ScalarVariable>
    <ScalarVariable name="omega_init[1]" valueReference="14" causality="parameter" variability="fixed" initial="exact" description="initial body rate"><Real unit="rad/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="omega_init[2]" valueReference="15" causality="parameter" variability="fixed" initial="exact" description="initial body rate"><Real unit="rad/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="omega_init[3]" valueReference="16" causality="parameter" variability="fixed" initial="exact" description="initial body rate"><Real unit="rad/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="Omega_init[1]" valueReference="17" causality="parameter" variability="fixed" initial="exact" description="initial wheel speed relative to the body"><Real unit="rad/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="Omega_init[2]" valueReference="18" causality="parameter" variability="fixed" initial="exact" description="initial wheel speed relative to the body"><Real unit="rad/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="Omega_init[3]" valueReference="19" causality="parameter" variability="fixed" initial="exact" description="initial wheel speed relative to the body"><Real unit="rad/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="I0[1,1]" valueReference="20" causality="parameter" variability="fixed" initial="exact" description="system inertia (body and wheels), Eq. 1"><Real unit="kg.m2" start="87.212"/></ScalarVariable>
    <ScalarVariable name="I0[1,2]" valueReference="21" causality="parameter" variability="fixed" initial="exact" description="system inertia (body and wheels), Eq. 1"><Real unit="kg.m2" start="-0.2237"/></ScalarVariable>
    <ScalarVariable name="I0[1,3]" valueReference="22" causality="parameter" variability="fixed" initial="exact" description="system inertia (body and wheels), Eq. 1"><Real unit="kg.m2" start="-0.2237"/></ScalarVariable>
    <ScalarVariable name="I0[2,1]" valueReference="23" causality="parameter" variability="fixed" initial="exact" description="system inertia (body and wheels), Eq. 1"><Real unit="kg.m2" start="-0.2237"/></ScalarVariable>
    <ScalarVariable name="I0[2,2]" valueReference="24" causality="parameter" variability="fixed" initial="exact" description="system inertia (body and wheels), Eq. 1"><Real unit="kg.m2" start="86.067"/></ScalarVariable>
    <ScalarVariable name="I0[2,3]" valueReference="25" causality="parameter" variability="fixed" initial="exact" description="system inertia (body and wheels), Eq. 1"><Real unit="kg.m2" start="-0.2237"/></ScalarVariable>
    <ScalarVariable name="I0[3,1]" valueReference="26" causality="parameter" variability="fixed" initial="exact" description="system inertia (body and wheels), Eq. 1"><Real unit="kg.m2" start="-0.2237"/></ScalarVariable>
    <ScalarVariable name="I0[3,2]" valueReference="27" causality="parameter" variability="fixed" initial="exact" description="system inertia (body and wheels), Eq. 1"><Real unit="kg.m2" start="-0.2237"/></ScalarVariable>
    <ScalarVariable name="I0[3,3]" valueReference="28" causality="parameter" variability="fixed" initial="exact" description="system inertia (body and wheels), Eq. 1"><Real unit="kg.m2" start="114.562"/></ScalarVariable>
    <ScalarVariable name="IA[1]" valueReference="29" causality="parameter" variability="fixed" initial="exact" description="wheel axial inertia"><Real unit="kg.m2" start="0.05"/></ScalarVariable>
    <ScalarVariable name="IA[2]" valueReference="30" causality="parameter" variability="fixed" initial="exact" description="wheel axial inertia"><Real unit="kg.m2" start="0.05"/></ScalarVariable>
    <ScalarVariable name="IA[3]" valueReference="31" causality="parameter" variability="fixed" initial="exact" description="wheel axial inertia"><Real unit="kg.m2" start="0.05"/></ScalarVariable>
    <ScalarVariable name="k_m" valueReference="32" causality="parameter" variability="fixed" initial="exact" description="motor torque constant = back-EMF constant (V.s/rad)"><Real unit="N.m/A" start="0.04"/></ScalarVariable>
    <ScalarVariable name="R" valueReference="33" causality="parameter" variability="fixed" initial="exact" description="winding resistance"><Real unit="Ohm" start="2.0"/></ScalarVariable>
    <ScalarVariable name="i_max" valueReference="34" causality="parameter" variability="fixed" initial="exact" description="driver current limit"><Real unit="A" start="5.0"/></ScalarVariable>
    <ScalarVariable name="V_bus" valueReference="35" causality="parameter" variability="fixed" initial="exact" description="supply voltage"><Real unit="V" start="28.0"/></ScalarVariable>
    <ScalarVariable name="friction_coulomb" valueReference="36" causality="parameter" variability="fixed" initial="exact" description="Coulomb friction torque"><Real unit="N.m" start="0.0"/></ScalarVariable>
    <ScalarVariable name="friction_viscous" valueReference="37" causality="parameter" variability="fixed" initial="exact" description="viscous friction coefficient"><Real unit="N.m.s/rad" start="0.0"/></ScalarVariable>
    <ScalarVariable name="friction_speed" valueReference="38" causality="parameter" variability="fixed" initial="exact" description="speed over which Coulomb friction is smoothed (tanh)"><Real unit="rad/s" start="0.5"/></ScalarVariable>
    <ScalarVariable name="Omega_max" valueReference="39" causality="parameter" variability="fixed" initial="exact" description="wheel speed limit"><Real unit="rad/s" start="628.3185307179587"/></ScalarVariable>
    <ScalarVariable name="gyro_noise_density" valueReference="40" causality="parameter" variability="fixed" initial="exact" description="gyro angle random walk"><Real unit="rad/s/sqrt(Hz)" start="0.0"/></ScalarVariable>
    <ScalarVariable name="gyro_bias[1]" valueReference="41" causality="parameter" variability="fixed" initial="exact" description="initial gyro bias"><Real unit="rad/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="gyro_bias[2]" valueReference="42" causality="parameter" variability="fixed" initial="exact" description="initial gyro bias"><Real unit="rad/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="gyro_bias[3]" valueReference="43" causality="parameter" variability="fixed" initial="exact" description="initial gyro bias"><Real unit="rad/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="gyro_bias_random_walk" valueReference="44" causality="parameter" variability="fixed" initial="exact" description="gyro bias random walk"><Real unit="rad/s/sqrt(s)" start="0.0"/></ScalarVariable>
    <ScalarVariable name="gyro_quantum" valueReference="45" causality="parameter" variability="fixed" initial="exact" description="gyro quantisation step (0: none)"><Real unit="rad/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="tach_resolution" valueReference="46" causality="parameter" variability="fixed" initial="exact" description="tachometer resolution (0: none)"><Real unit="rad/s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="st_noise" valueReference="47" causality="parameter" variability="fixed" initial="exact" description="star tracker noise, 1 sigma per axis"><Real unit="arcsec" start="0.0"/></ScalarVariable>
    <ScalarVariable name="st_rate" valueReference="48" causality="parameter" variability="fixed" initial="exact" description="star tracker sample rate (0: every step)"><Real unit="Hz" start="10.0"/></ScalarVariable>
    <ScalarVariable name="h_step" valueReference="49" causality="parameter" variability="fixed" initial="exact" description="internal RK4 sub-step"><Real unit="s" start="0.001"/></ScalarVariable>
    <ScalarVariable name="beta0" valueReference="100" causality="output" variability="continuous" description="attitude quaternion, scalar part (truth)"><Real unit="1"/></ScalarVariable>
    <ScalarVariable name="beta[1]" valueReference="101" causality="output" variability="continuous" description="attitude quaternion, vector part (truth)"><Real unit="1"/></ScalarVariable>
    <ScalarVariable name="beta[2]" valueReference="102" causality="output" variability="continuous" description="attitude quaternion, vector part (truth)"><Real unit="1"/></ScalarVariable>
    <ScalarVariable name="beta[3]" valueReference="103" causality="output" variability="continuous" description="attitude quaternion, vector part (truth)"><Real unit="1"/></ScalarVariable>
    <ScalarVariable name="omega[1]" valueReference="104" causality="output" variability="continuous" description="body rate (truth)"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="omega[2]" valueReference="105" causality="output" variability="continuous" description="body rate (truth)"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="omega[3]" valueReference="106" causality="output" variability="continuous" description="body rate (truth)"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="Omega[1]" valueReference="107" causality="output" variability="continuous" description="wheel speed relative to body (truth)"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="Omega[2]" valueReference="108" causality="output" variability="continuous" description="wheel speed relative to body (truth)"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="Omega[3]" valueReference="109" causality="output" variability="continuous" description="wheel speed relative to body (truth)"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="tau[1]" valueReference="110" causality="output" variability="continuous" description="torque the motor applied to the wheel, net of friction"><Real unit="N.m"/></ScalarVariable>
    <ScalarVariable name="tau[2]" valueReference="111" causality="output" variability="continuous" description="torque the motor applied to the wheel, net of friction"><Real unit="N.m"/></ScalarVariable>
    <ScalarVariable name="tau[3]" valueReference="112" causality="output" variability="continuous" description="torque the motor applied to the wheel, net of friction"><Real unit="N.m"/></ScalarVariable>
    <ScalarVariable name="i_motor[1]" valueReference="113" causality="output" variability="continuous" description="motor current"><Real unit="A"/></ScalarVariable>
    <ScalarVariable name="i_motor[2]" valueReference="114" causality="output" variability="continuous" description="motor current"><Real unit="A"/></ScalarVariable>
    <ScalarVariable name="i_motor[3]" valueReference="115" causality="output" variability="continuous" description="motor current"><Real unit="A"/></ScalarVariable>
    <ScalarVariable name="h_body[1]" valueReference="116" causality="output" variability="continuous" description="total angular momentum, body axes"><Real unit="N.m.s"/></ScalarVariable>
    <ScalarVariable name="h_body[2]" valueReference="117" causality="output" variability="continuous" description="total angular momentum, body axes"><Real unit="N.m.s"/></ScalarVariable>
    <ScalarVariable name="h_body[3]" valueReference="118" causality="output" variability="continuous" description="total angular momentum, body axes"><Real unit="N.m.s"/></ScalarVariable>
    <ScalarVariable name="h_inertial[1]" valueReference="119" causality="output" variability="continuous" description="total angular momentum, inertial axes"><Real unit="N.m.s"/></ScalarVariable>
    <ScalarVariable name="h_inertial[2]" valueReference="120" causality="output" variability="continuous" description="total angular momentum, inertial axes"><Real unit="N.m.s"/></ScalarVariable>
    <ScalarVariable name="h_inertial[3]" valueReference="121" causality="output" variability="continuous" description="total angular momentum, inertial axes"><Real unit="N.m.s"/></ScalarVariable>
    <ScalarVariable name="V_applied[1]" valueReference="122" causality="output" variability="continuous" description="voltage the driver delivered"><Real unit="V"/></ScalarVariable>
    <ScalarVariable name="V_applied[2]" valueReference="123" causality="output" variability="continuous" description="voltage the driver delivered"><Real unit="V"/></ScalarVariable>
    <ScalarVariable name="V_applied[3]" valueReference="124" causality="output" variability="continuous" description="voltage the driver delivered"><Real unit="V"/></ScalarVariable>
    <ScalarVariable name="gyro[1]" valueReference="125" causality="output" variability="continuous" description="gyro measurement"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="gyro[2]" valueReference="126" causality="output" variability="continuous" description="gyro measurement"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="gyro[3]" valueReference="127" causality="output" variability="continuous" description="gyro measurement"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="tach[1]" valueReference="128" causality="output" variability="continuous" description="tachometer measurement"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="tach[2]" valueReference="129" causality="output" variability="continuous" description="tachometer measurement"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="tach[3]" valueReference="130" causality="output" variability="continuous" description="tachometer measurement"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="st_beta0" valueReference="131" causality="output" variability="continuous" description="star tracker quaternion of the fix last delivered, scalar part"><Real unit="1"/></ScalarVariable>
    <ScalarVariable name="st_beta[1]" valueReference="132" causality="output" variability="continuous" description="star tracker quaternion, vector part"><Real unit="1"/></ScalarVariable>
    <ScalarVariable name="st_beta[2]" valueReference="133" causality="output" variability="continuous" description="star tracker quaternion, vector part"><Real unit="1"/></ScalarVariable>
    <ScalarVariable name="st_beta[3]" valueReference="134" causality="output" variability="continuous" description="star tracker quaternion, vector part"><Real unit="1"/></ScalarVariable>
    <ScalarVariable name="E_electrical" valueReference="135" causality="output" variability="continuous" description="electrical energy delivered to the motors"><Real unit="J"/></ScalarVariable>
    <ScalarVariable name="E_resistive" valueReference="136" causality="output" variability="continuous" description="energy dissipated in the windings"><Real unit="J"/></ScalarVariable>
    <ScalarVariable name="E_friction" valueReference="137" causality="output" variability="continuous" description="energy dissipated by wheel friction"><Real unit="J"/></ScalarVariable>
    <ScalarVariable name="E_kinetic" valueReference="138" causality="output" variability="continuous" description="kinetic energy of body and wheels"><Real unit="J"/></ScalarVariable>
    <ScalarVariable name="gyro_bias_now[1]" valueReference="139" causality="output" variability="continuous" description="the gyro bias now (truth: the turn-on bias after its random walk)"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="gyro_bias_now[2]" valueReference="140" causality="output" variability="continuous" description="the gyro bias now (truth: the turn-on bias after its random walk)"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="gyro_bias_now[3]" valueReference="141" causality="output" variability="continuous" description="the gyro bias now (truth: the turn-on bias after its random walk)"><Real unit="rad/s"/></ScalarVariable>
    <ScalarVariable name="seed" valueReference="200" causality="parameter" variability="fixed" initial="exact" description="sensor noise seed"><Integer start="1"/></ScalarVariable>
    <ScalarVariable name="saturated[1]" valueReference="300" causality="output" variability="discrete" description="the driver clamped voltage or current, or the speed limit acted, during the last step"><Boolean/></ScalarVariable>
    <ScalarVariable name="saturated[2]" valueReference="301" causality="output" variability="discrete" description="the driver clamped voltage or current, or the speed limit acted, during the last step"><Boolean/></ScalarVariable>
    <ScalarVariable name="saturated[3]" valueReference="302" causality="output" variability="discrete" description="the driver clamped voltage or current, or the speed limit acted, during the last step"><Boolean/></ScalarVariable>
    <ScalarVariable name="st_valid" valueReference="303" causality="output" variability="discrete" description="a star tracker fix was delivered at the end of the last step (exposed at st_time)"><Boolean/></ScalarVariable>
    <ScalarVariable name="driver[1]" valueReference="7" causality="input" variability="continuous" description="the share of i_max wheel 1's driver gives (1: whole, 0: failed open, no current)"><Real unit="1" start="1.0"/></ScalarVariable>
    <ScalarVariable name="driver[2]" valueReference="8" causality="input" variability="continuous" description="the share of i_max wheel 2's driver gives (1: whole, 0: failed open, no current)"><Real unit="1" start="1.0"/></ScalarVariable>
    <ScalarVariable name="driver[3]" valueReference="9" causality="input" variability="continuous" description="the share of i_max wheel 3's driver gives (1: whole, 0: failed open, no current)"><Real unit="1" start="1.0"/></ScalarVariable>
    <ScalarVariable name="st_latency" valueReference="50" causality="parameter" variability="fixed" initial="exact" description="star tracker: its fix is delivered this long after its exposure"><Real unit="s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="st_latency_jitter" valueReference="51" causality="parameter" variability="fixed" initial="exact" description="star tracker: the delivery's spread about st_latency, uniform (at most st_latency)"><Real unit="s" start="0.0"/></ScalarVariable>
    <ScalarVariable name="st_time" valueReference="142" causality="output" variability="discrete" description="the exposure time of the star tracker fix st_beta (the time tag)"><Real unit="s"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="47" dependencies=""/>
      <Unknown index="48" dependencies=""/>
      <Unknown index="49" dependencies=""/>
      <Unknown index="50" dependencies=""/>
      <Unknown index="51" dependencies=""/>
      <Unknown index="52" dependencies=""/>
      <Unknown index="53" dependencies=""/>
      <Unknown index="54" dependencies=""/>
      <Unknown index="55" dependencies=""/>
      <Unknown index="56" dependencies=""/>
      <Unknown index="57" dependencies=""/>
      <Unknown index="58" dependencies=""/>
      <Unknown index="59" dependencies=""/>
      <Unknown index="60" dependencies=""/>
      <Unknown index="61" dependencies=""/>
      <Unknown index="62" dependencies=""/>
      <Unknown index="63" dependencies=""/>
      <Unknown index="64" dependencies=""/>
      <Unknown index="65" dependencies=""/>
      <Unknown index="66" dependencies=""/>
      <Unknown index="67" dependencies=""/>
      <Unknown index="68" dependencies=""/>
      <Unknown index="69" dependencies=""/>
      <Unknown index="70" dependencies=""/>
      <Unknown index="71" dependencies=""/>
      <Unknown index="72" dependencies=""/>
      <Unknown index="73" dependencies=""/>
      <Unknown index="74" dependencies=""/>
      <Unknown index="75" dependencies=""/>
      <Unknown index="76" dependencies=""/>
      <Unknown index="77" dependencies=""/>
      <Unknown index="78" dependencies=""/>
      <Unknown index="79" dependencies=""/>
      <Unknown index="80" dependencies=""/>
      <Unknown index="81" dependencies=""/>
      <Unknown index="82" dependencies=""/>
      <Unknown index="83" dependencies=""/>
      <Unknown index="84" dependencies=""/>
      <Unknown index="85" dependencies=""/>
      <Unknown index="86" dependencies=""/>
      <Unknown index="87" dependencies=""/>
      <Unknown index="88" dependencies=""/>
      <Unknown index="90" dependencies=""/>
      <Unknown index="91" dependencies=""/>
      <Unknown index="92" dependencies=""/>
      <Unknown index="93" dependencies=""/>
      <Unknown index="99" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="50"/>
      <Unknown index="51"/>
      <Unknown index="52"/>
      <Unknown index="53"/>
      <Unknown index="54"/>
      <Unknown index="55"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
      <Unknown index="59"/>
      <Unknown index="60"/>
      <Unknown index="61"/>
      <Unknown index="62"/>
      <Unknown index="63"/>
      <Unknown index="64"/>
      <Unknown index="65"/>
      <Unknown index="66"/>
      <Unknown index="67"/>
      <Unknown index="68"/>
      <Unknown index="69"/>
      <Unknown index="70"/>
      <Unknown index="71"/>
      <Unknown index="72"/>
      <Unknown index="73"/>
      <Unknown index="74"/>
      <Unknown index="75"/>
      <Unknown index="76"/>
      <Unknown index="77"/>
      <Unknown index="78"/>
      <Unknown index="79"/>
      <Unknown index="80"/>
      <Unknown index="81"/>
      <Unknown index="82"/>
      <Unknown index="83"/>
      <Unknown index="84"/>
      <Unknown index="85"/>
      <Unknown index="86"/>
      <Unknown index="87"/>
      <Unknown index="88"/>
      <Unknown index="90"/>
      <Unknown index="91"/>
      <Unknown index="92"/>
      <Unknown index="93"/>
      <Unknown index="99"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
