<?xml version="1.0" encoding="UTF-8"?>
<!-- A deliberately foreign engine FMU for the port-map test: its own names and SI units.
     Torque_kNm = k * FuelMass_g * 1e3 filtered with time constant tau; Boost_bar follows fuel. -->
<fmiModelDescription fmiVersion="2.0" modelName="toy_engine" guid="{6b1d9a52-3c55-4c1e-9f0a-7d2f00c0ffee}"
  generationTool="hand-written" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="toy_engine" canHandleVariableCommunicationStepSize="true">
    <SourceFiles><File name="toy_engine.c"/></SourceFiles>
  </CoSimulation>
  <UnitDefinitions><Unit name="rad/s"/><Unit name="g"/><Unit name="kN.m"/><Unit name="bar"/><Unit name="s"/><Unit name="1"/></UnitDefinitions>
  <ModelVariables>
    <ScalarVariable name="EngSpd" valueReference="0" causality="input" variability="continuous"><Real unit="rad/s" start="100"/></ScalarVariable>
    <ScalarVariable name="FuelMass" valueReference="1" causality="input" variability="continuous"><Real unit="g" start="0"/></ScalarVariable>
    <ScalarVariable name="Torque_kNm" valueReference="2" causality="output" variability="continuous" initial="calculated"><Real unit="kN.m"/></ScalarVariable>
    <ScalarVariable name="Boost_bar" valueReference="3" causality="output" variability="continuous" initial="calculated"><Real unit="bar"/></ScalarVariable>
    <ScalarVariable name="tau" valueReference="4" causality="parameter" variability="fixed" initial="exact"><Real unit="s" start="0.5"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="5" causality="parameter" variability="fixed" initial="exact"><Real unit="1" start="0.005"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="3"/><Unknown index="4"/></Outputs>
    <InitialUnknowns><Unknown index="3"/><Unknown index="4"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
