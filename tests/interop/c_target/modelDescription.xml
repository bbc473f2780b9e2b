<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="LineTarget" guid="{3f2b8c1e-5a6d-4e7f-8b9c-0a1b2c3d4e5f}"
  description="A target on a straight line at constant speed, hand-written in C (test FMU for the target role)"
  generationTool="auvtrack tests" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="LineTarget" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
  </UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="300" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/></ScalarVariable>
    <ScalarVariable name="vx" valueReference="2" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/></ScalarVariable>
    <ScalarVariable name="vy" valueReference="3" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/></ScalarVariable>
    <ScalarVariable name="heading" valueReference="4" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/></ScalarVariable>
    <ScalarVariable name="speed" valueReference="5" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/></ScalarVariable>
    <ScalarVariable name="x0" valueReference="6" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="300"/></ScalarVariable>
    <ScalarVariable name="y0" valueReference="7" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="300"/></ScalarVariable>
    <ScalarVariable name="course" valueReference="8" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" start="0"/></ScalarVariable>
    <ScalarVariable name="ground_speed" valueReference="9" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" start="0.4363323129985824"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1" dependencies="7 9 10"/>
      <Unknown index="2" dependencies="8 9 10"/>
      <Unknown index="3" dependencies="9 10"/>
      <Unknown index="4" dependencies="9 10"/>
      <Unknown index="5" dependencies="9"/>
      <Unknown index="6" dependencies="10"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
