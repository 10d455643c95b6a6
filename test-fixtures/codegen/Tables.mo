package TablesFixture "The table objects of ModelicaStandardTables as the MSL declares them (CombiTimeTable, CombiTable1D, CombiTable2D): external objects whose lookups are external C functions"
  type Smoothness = enumeration(LinearSegments, ContinuousDerivative, ConstantSegments, MonotoneContinuousDerivative1, MonotoneContinuousDerivative2, ModifiedContinuousDerivative);
  type Extrapolation = enumeration(HoldLastPoint, LastTwoPoints, Periodic, NoExtrapolation);
  type TimeEvents = enumeration(Always, AtDiscontinuities, NoTimeEvents);

  class ExternalCombiTimeTable
    extends ExternalObject;
    function constructor
      input String tableName;
      input String fileName;
      input Real table[:, :];
      input Real startTime;
      input Integer columns[:];
      input Smoothness smoothness;
      input Extrapolation extrapolation;
      input Real shiftTime = 0.0;
      input TimeEvents timeEvents = TimeEvents.Always;
      input Boolean verboseRead = true;
      input String delimiter = ",";
      input Integer nHeaderLines = 0;
      output ExternalCombiTimeTable externalCombiTimeTable;
    external "C" externalCombiTimeTable = ModelicaStandardTables_CombiTimeTable_init3(fileName, tableName, table, size(table, 1), size(table, 2), startTime, columns, size(columns, 1), smoothness, extrapolation, shiftTime, timeEvents, verboseRead, delimiter, nHeaderLines);
    end constructor;

    function destructor
      input ExternalCombiTimeTable externalCombiTimeTable;
    external "C" ModelicaStandardTables_CombiTimeTable_close(externalCombiTimeTable);
    end destructor;
  end ExternalCombiTimeTable;

  class ExternalCombiTable1D
    extends ExternalObject;
    function constructor
      input String tableName;
      input String fileName;
      input Real table[:, :];
      input Integer columns[:];
      input Smoothness smoothness;
      input Extrapolation extrapolation = Extrapolation.LastTwoPoints;
      input Boolean verboseRead = true;
      input String delimiter = ",";
      input Integer nHeaderLines = 0;
      output ExternalCombiTable1D externalCombiTable1D;
    external "C" externalCombiTable1D = ModelicaStandardTables_CombiTable1D_init3(fileName, tableName, table, size(table, 1), size(table, 2), columns, size(columns, 1), smoothness, extrapolation, verboseRead, delimiter, nHeaderLines);
    end constructor;

    function destructor
      input ExternalCombiTable1D externalCombiTable1D;
    external "C" ModelicaStandardTables_CombiTable1D_close(externalCombiTable1D);
    end destructor;
  end ExternalCombiTable1D;

  class ExternalCombiTable2D
    extends ExternalObject;
    function constructor
      input String tableName;
      input String fileName;
      input Real table[:, :];
      input Smoothness smoothness;
      input Extrapolation extrapolation = Extrapolation.LastTwoPoints;
      input Boolean verboseRead = true;
      input String delimiter = ",";
      input Integer nHeaderLines = 0;
      output ExternalCombiTable2D externalCombiTable2D;
    external "C" externalCombiTable2D = ModelicaStandardTables_CombiTable2D_init3(fileName, tableName, table, size(table, 1), size(table, 2), smoothness, extrapolation, verboseRead, delimiter, nHeaderLines);
    end constructor;

    function destructor
      input ExternalCombiTable2D externalCombiTable2D;
    external "C" ModelicaStandardTables_CombiTable2D_close(externalCombiTable2D);
    end destructor;
  end ExternalCombiTable2D;

  pure function getTimeTableValue
    input ExternalCombiTimeTable tableID;
    input Integer icol;
    input Real timeIn;
    discrete input Real nextTimeEvent;
    discrete input Real pre_nextTimeEvent;
    output Real y;
  external "C" y = ModelicaStandardTables_CombiTimeTable_getValue(tableID, icol, timeIn, nextTimeEvent, pre_nextTimeEvent);
  end getTimeTableValue;

  pure function getNextTimeEvent
    input ExternalCombiTimeTable tableID;
    input Real timeIn;
    output Real nextTimeEvent;
  external "C" nextTimeEvent = ModelicaStandardTables_CombiTimeTable_nextTimeEvent(tableID, timeIn);
  end getNextTimeEvent;

  pure function getTable1DValue
    input ExternalCombiTable1D tableID;
    input Integer icol;
    input Real u;
    output Real y;
  external "C" y = ModelicaStandardTables_CombiTable1D_getValue(tableID, icol, u);
  end getTable1DValue;

  pure function getTable2DValue
    input ExternalCombiTable2D tableID;
    input Real u1;
    input Real u2;
    output Real y;
  external "C" y = ModelicaStandardTables_CombiTable2D_getValue(tableID, u1, u2);
  end getTable2DValue;

  block TimeTable "CombiTimeTable with two output columns"
    parameter Real table[:, :];
    parameter Smoothness smoothness = Smoothness.LinearSegments;
    parameter Extrapolation extrapolation = Extrapolation.LastTwoPoints;
    parameter Real startTime = 0.0;
    parameter Real shiftTime = 0.0;
    parameter TimeEvents timeEvents = TimeEvents.Always;
    parameter String tableName = "NoName";
    parameter String fileName = "NoName";
    output Real y[2];
  protected
    parameter ExternalCombiTimeTable tableID = ExternalCombiTimeTable(tableName, fileName, table, startTime, {2, 3}, smoothness, extrapolation, shiftTime, timeEvents, false);
    discrete Real nextTimeEvent(start = 0, fixed = true);
  equation
    when {time >= pre(nextTimeEvent), initial()} then
      nextTimeEvent = getNextTimeEvent(tableID, time);
    end when;
    for i in 1:2 loop
      y[i] = getTimeTableValue(tableID, i, time, nextTimeEvent, pre(nextTimeEvent));
    end for;
  end TimeTable;

  block Table1D "CombiTable1D with two output columns"
    parameter Real table[:, :];
    parameter Smoothness smoothness = Smoothness.LinearSegments;
    parameter Extrapolation extrapolation = Extrapolation.LastTwoPoints;
    input Real u;
    output Real y[2];
  protected
    parameter ExternalCombiTable1D tableID = ExternalCombiTable1D("NoName", "NoName", table, {2, 3}, smoothness, extrapolation, false);
  equation
    for i in 1:2 loop
      y[i] = getTable1DValue(tableID, i, u);
    end for;
  end Table1D;

  block Table2D "CombiTable2D"
    parameter Real table[:, :];
    parameter Smoothness smoothness = Smoothness.LinearSegments;
    parameter Extrapolation extrapolation = Extrapolation.LastTwoPoints;
    input Real u1;
    input Real u2;
    output Real y;
  protected
    parameter ExternalCombiTable2D tableID = ExternalCombiTable2D("NoName", "NoName", table, smoothness, extrapolation, false);
  equation
    y = getTable2DValue(tableID, u1, u2);
  end Table2D;
end TablesFixture;

model Tables "Every kind of table with each smoothness and extrapolation option, integrated"
  import TablesFixture.*;
  constant Real data[:, :] = [0, 0, 1; 0.5, 1, 0.5; 1.2, 0.3, 2; 2, 2, 2; 3, 1, -1; 3.5, 1.5, 0];
  constant Real jump[:, :] = [0, 0, 1; 1, 1, 0; 1, 2, 3; 2, 1, 1; 3, 0, 2];
  constant Real grid[:, :] = [0, 0, 1, 2.5; 0, 1, 2, 0; 1.5, 3, -1, 2; 4, 0, 1, 5];
  TimeTable linear(table = jump);
  TimeTable akima(table = data, smoothness = Smoothness.ContinuousDerivative, extrapolation = Extrapolation.Periodic, shiftTime = 0.2);
  TimeTable stairs(table = jump, smoothness = Smoothness.ConstantSegments, extrapolation = Extrapolation.HoldLastPoint, startTime = 0.5, timeEvents = TimeEvents.AtDiscontinuities);
  TimeTable fritsch(table = data, smoothness = Smoothness.MonotoneContinuousDerivative1, extrapolation = Extrapolation.LastTwoPoints, timeEvents = TimeEvents.NoTimeEvents);
  Table1D steffen(table = data, smoothness = Smoothness.MonotoneContinuousDerivative2, u = 2 * sin(3 * time) + 1.5);
  Table1D makima(table = data, smoothness = Smoothness.ModifiedContinuousDerivative, extrapolation = Extrapolation.HoldLastPoint, u = 4.5 * sin(time));
  Table1D periodic(table = data, extrapolation = Extrapolation.Periodic, u = 3 * time);
  Table2D bilinear(table = grid, u1 = time, u2 = 1.2 * cos(2 * time) + 1);
  Table2D blocks(table = grid, smoothness = Smoothness.ConstantSegments, extrapolation = Extrapolation.HoldLastPoint, u1 = time, u2 = 2 * sin(time));
  Real x[4](each start = 0, each fixed = true) "integrals of the outputs";
equation
  der(x[1]) = linear.y[1] + stairs.y[2];
  der(x[2]) = akima.y[1] - akima.y[2] + fritsch.y[2];
  der(x[3]) = steffen.y[1] + makima.y[2] - x[3];
  der(x[4]) = periodic.y[1] * bilinear.y + blocks.y;
  annotation(experiment(StopTime = 4, Interval = 0.01, Tolerance = 1e-10));
end Tables;
