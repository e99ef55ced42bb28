<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="VendorMotor"
  guid="{8c5b7e9e-2f43-4f0b-9d6e-6a1c3b7d0e52}"
  description="Brushed DC gearmotor, 18 V class (FAULHABER 3890 CR-like defaults): armature R-L circuit integrated exactly per step, drive current and voltage limits, viscous and smoothed Coulomb friction, lossy gearbox. Output-shaft speed in, output torque out."
  author="tvc-cosim vendor model"
  version="1.0.0"
  generationTool="hand-written C (fmus/vendor_motor_c)"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="vendor_motor"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="vendor_motor_fmi2.c"/>
      <File name="vendor_motor_model.c"/>
    </SourceFiles>
  </CoSimulation>

  <UnitDefinitions>
    <Unit name="1"><BaseUnit/></Unit>
    <Unit name="A"><BaseUnit A="1"/></Unit>
    <Unit name="H"><BaseUnit kg="1" m="2" s="-2" A="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="N.m/A"><BaseUnit kg="1" m="2" s="-2" A="-1"/></Unit>
    <Unit name="Ohm"><BaseUnit kg="1" m="2" s="-3" A="-2"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
    <Unit name="V.s/rad"><BaseUnit kg="1" m="2" s="-2" A="-1" rad="-1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="Errors (always reported)"/>
    <Category name="logStatusWarning" description="Warnings (always reported)"/>
    <Category name="logLimiter" description="Current limiter engaging and releasing"/>
    <Category name="logCalls" description="FMI function calls"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>

  <ModelVariables>
    <!-- 1 --> <ScalarVariable name="u_cmd" valueReference="0" causality="input" variability="continuous"
      description="Commanded terminal voltage (limited to +-u_max by the drive)">
      <Real unit="V" start="0"/></ScalarVariable>
    <!-- 2 --> <ScalarVariable name="w_out" valueReference="1" causality="input" variability="continuous"
      description="Output-shaft speed">
      <Real unit="rad/s" start="0"/></ScalarVariable>
    <!-- 3 --> <ScalarVariable name="phi_out" valueReference="2" causality="input" variability="continuous"
      description="Output-shaft angle (not used by this rigid model; for compliant-gear variants)">
      <Real unit="rad" start="0"/></ScalarVariable>

    <!-- 4 --> <ScalarVariable name="T_out" valueReference="3" causality="output" variability="continuous" initial="calculated"
      description="Torque on the output shaft, n_gear T_shaft eta^s (s = +1 motor driving, -1 back-driven)">
      <Real unit="N.m"/></ScalarVariable>
    <!-- 5 --> <ScalarVariable name="i_a" valueReference="4" causality="output" variability="continuous" initial="calculated"
      description="Armature current (state), |i_a| &lt;= i_max">
      <Real unit="A"/></ScalarVariable>
    <!-- 6 --> <ScalarVariable name="w_m" valueReference="5" causality="output" variability="continuous" initial="calculated"
      description="Motor speed n_gear w_out">
      <Real unit="rad/s"/></ScalarVariable>
    <!-- 7 --> <ScalarVariable name="T_m" valueReference="6" causality="output" variability="continuous" initial="calculated"
      description="Electromagnetic motor torque k_t i_a">
      <Real unit="N.m"/></ScalarVariable>
    <!-- 8 --> <ScalarVariable name="u_term" valueReference="7" causality="output" variability="continuous" initial="calculated"
      description="Terminal voltage applied by the drive (after the voltage and current limits)">
      <Real unit="V"/></ScalarVariable>

    <!-- 9 --> <ScalarVariable name="R_a" valueReference="8" causality="parameter" variability="fixed" initial="exact"
      description="Armature resistance (18 V / 79 A stall current)">
      <Real unit="Ohm" start="0.22784810126582278"/></ScalarVariable>
    <!-- 10 --> <ScalarVariable name="L_a" valueReference="9" causality="parameter" variability="fixed" initial="exact"
      description="Armature inductance (assumed)">
      <Real unit="H" start="0.0001"/></ScalarVariable>
    <!-- 11 --> <ScalarVariable name="k_t" valueReference="10" causality="parameter" variability="fixed" initial="exact"
      description="Torque constant (2.65 N.m stall torque / 79 A)">
      <Real unit="N.m/A" start="0.03354430379746835"/></ScalarVariable>
    <!-- 12 --> <ScalarVariable name="k_e" valueReference="11" causality="parameter" variability="fixed" initial="exact"
      description="Back-EMF constant (18 V / 540 rad/s no-load speed)">
      <Real unit="V.s/rad" start="0.03333333333333333"/></ScalarVariable>
    <!-- 13 --> <ScalarVariable name="J_m" valueReference="12" causality="parameter" variability="fixed" initial="exact"
      description="Rotor inertia (164 g.cm2)">
      <Real unit="kg.m2" start="1.64e-05"/></ScalarVariable>
    <!-- 14 --> <ScalarVariable name="b_v" valueReference="13" causality="parameter" variability="fixed" initial="exact"
      description="Viscous friction at the motor shaft (10 mN.m at 540 rad/s)">
      <Real unit="N.m.s/rad" start="1.8518518518518518e-05"/></ScalarVariable>
    <!-- 15 --> <ScalarVariable name="T_c" valueReference="14" causality="parameter" variability="fixed" initial="exact"
      description="Coulomb friction at the motor shaft (assumed)">
      <Real unit="N.m" start="0.005"/></ScalarVariable>
    <!-- 16 --> <ScalarVariable name="w_eps" valueReference="15" causality="parameter" variability="fixed" initial="exact"
      description="Motor-speed scale of the tanh smoothing of Coulomb friction and gearbox efficiency (assumed)">
      <Real unit="rad/s" start="0.5"/></ScalarVariable>
    <!-- 17 --> <ScalarVariable name="eta" valueReference="16" causality="parameter" variability="fixed" initial="exact"
      description="Gearbox efficiency, 0 &lt; eta &lt;= 1 (assumed)">
      <Real unit="1" start="0.9"/></ScalarVariable>
    <!-- 18 --> <ScalarVariable name="n_gear" valueReference="17" causality="parameter" variability="fixed" initial="exact"
      description="Gear ratio, motor speed / output-shaft speed">
      <Real unit="1" start="10"/></ScalarVariable>
    <!-- 19 --> <ScalarVariable name="i_max" valueReference="18" causality="parameter" variability="fixed" initial="exact"
      description="Drive current limit (assumed)">
      <Real unit="A" start="40"/></ScalarVariable>
    <!-- 20 --> <ScalarVariable name="u_max" valueReference="19" causality="parameter" variability="fixed" initial="exact"
      description="Drive terminal-voltage limit (rated voltage)">
      <Real unit="V" start="18"/></ScalarVariable>
    <!-- 21 --> <ScalarVariable name="i_a0" valueReference="20" causality="parameter" variability="fixed" initial="exact"
      description="Armature current at the start time, |i_a0| &lt;= i_max">
      <Real unit="A" start="0"/></ScalarVariable>

    <!-- 22 --> <ScalarVariable name="J_out" valueReference="21" causality="calculatedParameter" variability="fixed" initial="calculated"
      description="Rotor inertia reflected to the output shaft, J_m n_gear^2 (the drive inertia the load model must carry)">
      <Real unit="kg.m2"/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="4" dependencies="2" dependenciesKind="dependent"/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies="2" dependenciesKind="fixed"/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies="1 2" dependenciesKind="dependent dependent"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4" dependencies="2 11 14 15 16 17 18 21"/>
      <Unknown index="5" dependencies="21"/>
      <Unknown index="6" dependencies="2 18"/>
      <Unknown index="7" dependencies="11 21"/>
      <Unknown index="8" dependencies="1 2 9 12 18 19 20 21"/>
      <Unknown index="22" dependencies="13 18"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
